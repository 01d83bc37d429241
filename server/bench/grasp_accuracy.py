"""`houston bench grasp`: the grasp policies' accuracy on stored demonstrations, per arm and
axis: every crop of a demonstration folder the policies did not train on (a collection with
another seed, or a lab's own), voted on by the ensemble in use and checked against its label.

Issue 40's target is on the offsets that matter for a grasp (at least 1 mm across the wire):
there a wrong vote walks the jaws away from the wire. Below it the grasp holds either way.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from houston.control.crops import AXES
from houston.control.demos import FAR_OFFSET_MM, MANIFEST, DemoDataset
from houston.control.grasp_net import load_policy
from houston.core.bench import ARM_NAMES
from houston.server.bench.target import Target

__all__ = [
    "LARGE_ARM_ERROR_MM",
    "TARGET_FAR_ACCURACY",
    "AxisAccuracy",
    "GraspAccuracy",
    "grasp_accuracy",
]

TARGET_FAR_ACCURACY = 0.97
"""Issue 40's held-out accuracy on offsets >= FAR_OFFSET_MM, each arm and axis."""
LARGE_ARM_ERROR_MM = 7.0
"""The receiving arm's own error across the table (mm, true jaws less the encoders', x-y) from
which a handover fails about a third of the time (docs/eval/why, issue 40): where a crop centred
on the encoders' jaws shows the jaws far from its centre."""


@dataclass(frozen=True)
class AxisAccuracy:
    """One ensemble's votes on one arm's crops of one axis: how many, right of all, and on
    offsets >= FAR_OFFSET_MM (how many, right); the accuracies nan where there are none."""

    arm: str
    axis: str
    samples: int
    right: int
    far_samples: int
    far_right: int
    large_error_samples: int = 0
    large_error_right: int = 0

    @property
    def accuracy(self) -> float:
        return self.right / self.samples if self.samples else float("nan")

    @property
    def far_accuracy(self) -> float:
        return self.far_right / self.far_samples if self.far_samples else float("nan")

    @property
    def large_error_accuracy(self) -> float:
        return self.large_error_right / self.large_error_samples if self.large_error_samples else float("nan")


@dataclass(frozen=True)
class GraspAccuracy:
    """Per arm and axis, the ensembles' accuracy on a folder of demonstrations."""

    data: Path
    grasp: Path | None
    axes: tuple[AxisAccuracy, ...]

    def lines(self) -> list[str]:
        weights = "the shipped policies" if self.grasp is None else f"the policies in {self.grasp}"
        out = [f"grasp policies: {weights} on the demonstrations in {self.data}"]
        for a in self.axes:
            out.append(
                f"  {a.arm} pi_{a.axis}: {a.samples} crops, {100 * a.accuracy:.1f}% right; "
                f"offsets >= {FAR_OFFSET_MM:g} mm: {a.far_samples} crops, {100 * a.far_accuracy:.1f}% right"
                + (
                    f"; of those, the arm's own error >= {LARGE_ARM_ERROR_MM:g} mm:"
                    f" {a.large_error_samples} crops, {100 * a.large_error_accuracy:.1f}% right"
                    if a.large_error_samples
                    else ""
                )
            )
        for a in self.axes:
            if a.far_samples:
                bound = f">= {100 * TARGET_FAR_ACCURACY:.0f}%"
                target = Target(
                    f"{a.arm} pi_{a.axis} on offsets >= {FAR_OFFSET_MM:g} mm {bound}",
                    f"{100 * a.far_accuracy:.1f}%",
                    a.far_accuracy >= TARGET_FAR_ACCURACY,
                )
                out.append(target.line())
        return out


def _arm_error_xy_mm(entry: dict) -> float:
    """The arm's own error across the table a crop recorded (mm); nan where it recorded none."""
    error = entry.get("arm_error_mm")
    return (
        float(np.hypot(error[0], error[1])) if isinstance(error, list) and len(error) >= 2 else float("nan")
    )


def grasp_accuracy(data: Path, grasp: Path | None = None) -> GraspAccuracy:
    """The accuracy of the ensembles in `grasp` (none: the shipped ones) on every automatic-offset
    crop in the demonstration folder `data` (an operator's labels have no offset and count only in
    the overall figure)."""
    if not (Path(data) / MANIFEST).is_file():  # nothing to read, and nothing made where there is none
        return GraspAccuracy(Path(data), grasp, ())
    dataset = DemoDataset(data)
    entries = dataset.entries()
    found = []
    for arm in ARM_NAMES:
        for axis in AXES:
            mine = [e for e in entries if e["arm"] == arm and e["axis"] == axis]
            if not mine:
                continue
            ensemble = load_policy(grasp, arm, axis)
            right = np.array([ensemble.direction(dataset.read_crop(e)) == int(e["label"]) for e in mine])
            offset = np.array([abs(float(e.get("offset_mm", float("nan")))) for e in mine])
            far = offset >= FAR_OFFSET_MM  # nan (no offset recorded) is not far
            large = far & (np.array([_arm_error_xy_mm(e) for e in mine]) >= LARGE_ARM_ERROR_MM)
            found.append(
                AxisAccuracy(
                    arm,
                    axis,
                    len(mine),
                    int(right.sum()),
                    int(far.sum()),
                    int(right[far].sum()),
                    int(large.sum()),
                    int(right[large].sum()),
                )
            )
    return GraspAccuracy(Path(data), grasp, tuple(found))
