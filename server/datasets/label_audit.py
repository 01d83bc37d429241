"""The scorer of self-collected demonstrations: how often their labels point the wrong way.

Kept apart from the collector (`houston.server.datasets.self_demonstrations`), which reads no
truth: `TruthScorer` listens to the collection in process and, being the scorer, reads the
simulator's truth beside each sample into `audit/truth.jsonl`, a file the collector never reads.
`audit_labels` then compares each sample's label with the truth, per arm and axis.

The truth of a sample, as `houston collect` labels (only the offset across the wire counts, along
the sample's axis): where the receiver's jaws really are across the true wire, measured from the
true wire line at the place the probing found (the true centreline point nearest to where the
true jaws' axis meets the wire's height when the receiver stood over the wire it found, and the
true wire's direction there). Two readings of "where the jaws are", both recorded:

- `axis`: where the true jaws' axis meets the wire's height (where they close if they come down
  along it), what the jaws' probing measures;
- `grip`: the true grip point (`LND_JAW.grip_point`, 6 mm along the jaws) seen from above, what
  `houston collect` labels by. The two differ by the jaws' true tilt times their height above the
  wire (a degree of tilt is 0.3 mm at 16 mm).

mm and the world frame throughout.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from houston.control.demos import DemoDataset, axis_vector
from houston.control.grasp_geometry import across_wire_horizontal
from houston.control.wire_probe import WireFix
from houston.core.records import JsonlManifest
from houston.core.tool import LND_JAW
from houston.sim.world import SimWorld

__all__ = ["TRUTH_FILE", "AuditRow", "TruthScorer", "audit_labels", "format_audit"]

TRUTH_FILE = "audit/truth.jsonl"
"""Where in a self-collected dataset the scorer writes the truth beside each sample."""


def _axis_at(T_world_tool: np.ndarray, height_m: float) -> np.ndarray:
    """Where the jaws' axis of `T_world_tool` (4, 4) meets the height `height_m` (world, (3,))."""
    c, z = T_world_tool[:3, 3], T_world_tool[:3, 2]
    return c + z * (height_m - c[2]) / (z[2] if abs(z[2]) > 1e-6 else 1e-6)


class TruthScorer:
    """The scorer beside a self-supervised collection in process: reads `world`'s truth when the
    collection tells it of a reference or a sample (`CollectionListener`) and appends it to
    `out`/`TRUTH_FILE`."""

    def __init__(self, world: SimWorld, out: Path) -> None:
        self.world = world
        path = Path(out) / TRUTH_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        self._file = JsonlManifest(path)
        self._ref: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def reference(self, arm: str, demo: int, fix: WireFix) -> None:
        """The receiver stands over the wire it found: fix the true wire line there."""
        pts = self.world.needle_points_world()
        T = self.world.T_world_tool_true(arm)
        axis = np.array([_axis_at(T, float(p[2])) for p in pts])
        i = int(np.argmin(np.linalg.norm((axis - pts)[:, :2], axis=1)))
        j0, j1 = max(i - 1, 0), min(i + 1, len(pts) - 1)
        self._ref[arm] = (pts[i], across_wire_horizontal(pts[j1] - pts[j0]))

    def sample(self, entry: dict[str, Any]) -> None:
        """A sample was stored with the receiver where its crop was taken: record its truth."""
        arm, axis = entry["arm"], entry["axis"]
        p0, n0 = self._ref[arm]
        T = self.world.T_world_tool_true(arm)
        along = float(n0 @ axis_vector(axis))
        at_axis = float((_axis_at(T, float(p0[2])) - p0) @ n0) * along
        at_grip = float((LND_JAW.grip_point(T) - p0) @ n0) * along
        self._file.append(
            {
                "id": entry["id"],
                "arm": arm,
                "axis": axis,
                "label": entry["label"],
                "demo": entry.get("demo"),
                "axis_mm": round(at_axis * 1e3, 4),
                "grip_mm": round(at_grip * 1e3, 4),
            }
        )


@dataclass(frozen=True)
class AuditRow:
    """One arm and axis: samples scored and labels the wrong way by each truth (axis, grip)."""

    arm: str
    axis: str
    samples: int
    wrong_axis: int
    wrong_grip: int

    @property
    def wrong_axis_share(self) -> float:
        return self.wrong_axis / self.samples if self.samples else float("nan")

    @property
    def wrong_grip_share(self) -> float:
        return self.wrong_grip / self.samples if self.samples else float("nan")


def _wrong(label: int, truth_mm: float) -> bool:
    """A label points the wrong way when it does not undo the true offset."""
    return truth_mm != 0 and label != -int(np.sign(truth_mm))


def audit_labels(out: Path) -> list[AuditRow]:
    """Per arm and axis, the share of labels of the dataset in `out` that point the wrong way
    against the truth its scorer recorded (samples without a truth are left out)."""
    truth = {int(t["id"]): t for t in JsonlManifest(Path(out) / TRUTH_FILE).entries()}
    rows: dict[tuple[str, str], list[int]] = {}
    for e in DemoDataset(out).entries():
        t = truth.get(int(e["id"]))
        if t is None:
            continue
        counts = rows.setdefault((e["arm"], e["axis"]), [0, 0, 0])
        counts[0] += 1
        counts[1] += _wrong(int(e["label"]), float(t["axis_mm"]))
        counts[2] += _wrong(int(e["label"]), float(t["grip_mm"]))
    return [AuditRow(arm, axis, *c) for (arm, axis), c in sorted(rows.items())]


def format_audit(rows: Iterable[AuditRow]) -> list[str]:
    """The audit as lines: per arm and axis, samples and the wrong-direction share by each truth."""
    lines = [
        "labels the wrong way against the truth (axis: the jaws' axis at the wire; grip: the grip point)"
    ]
    for r in rows:
        lines.append(
            f"  {r.arm} {r.axis}: {r.samples} samples, axis {r.wrong_axis} ({r.wrong_axis_share:.1%}),"
            f" grip {r.wrong_grip} ({r.wrong_grip_share:.1%})"
        )
    return lines
