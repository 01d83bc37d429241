"""The fault suite's kill -9 of `houston collect` mid-write, at random moments. It must hold:
the dataset loads, keeps labels, and every label it keeps has a crop that reads (none torn)."""

from __future__ import annotations

import random
import tempfile
from pathlib import Path

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import cli, kill_at_random

__all__ = ["kill_collect"]


def kill_collect(kills: int, seed: int = 0) -> FaultResult:
    """kill -9 of `houston collect` mid-write: every label has its crop, the dataset loads."""
    import cv2

    from houston.control.demos import MANIFEST, DemoDataset

    rng = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demos"
        cmd = cli("collect", "--out", str(out), "--demos", "50", "--arms", "PSM2", "--seed", str(seed))
        manifest = out / MANIFEST
        landed = kill_at_random(cmd, kills, rng, lambda: manifest.exists(), 4.0)
        dataset = DemoDataset(out)
        entries = dataset.entries()
        unreadable = sum(cv2.imread(str(out / e["crop"])) is None for e in entries)
        lines = (
            [line for line in manifest.read_text().splitlines() if line.strip()] if manifest.exists() else []
        )
        orphans = len(lines) - len(entries)
    return FaultResult(
        "kill -9 of houston collect",
        unreadable == 0 and len(entries) > 0,
        {
            "kills": f"{landed} of {kills} landed",
            "labels kept": str(len(entries)),
            "torn or unreadable": str(unreadable),
            "lines without a crop": str(orphans),
        },
    )
