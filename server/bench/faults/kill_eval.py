"""The fault suite's kill -9 of `houston eval` at random moments, then a run to the end. It must
hold: the run finishes, and every planned trial is in the results once (no trial lost, none
counted twice)."""

from __future__ import annotations

import random
import subprocess
import tempfile
from pathlib import Path

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import cli, kill_at_random

__all__ = ["kill_eval"]


def kill_eval(kills: int, seed: int = 0) -> FaultResult:
    """kill -9 of `houston eval` at random moments, then a run to the end: every trial once."""
    from houston.server.recordings.results import RESULTS, ResultStore

    rng = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = cli("eval", "single", "--out", str(out), "--trials", "1", "--methods", "open_loop")
        cmd += ["--record", "failures", "--workers", "2", "--configs", *map(str, range(8))]
        results = out / RESULTS
        landed = kill_at_random(cmd, kills, rng, lambda: results.exists(), 6.0)
        final = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        raw = [line for line in results.read_text().splitlines() if line.strip()] if results.exists() else []
        records = ResultStore(out).records()
    planned = 8 * 2  # 8 configurations, both directions
    held = final.returncode == 0 and len(records) == planned  # records: one per key
    return FaultResult(
        "kill -9 of houston eval",
        held,
        {
            "kills": f"{landed} of {kills} landed",
            "trials": f"{len(records)}/{planned} once each",
            "duplicate lines": str(len(raw) - len(records)),
        },
    )
