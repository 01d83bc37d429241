"""Why a failed trial failed: its chain of evidence (what the scorer saw at the grasp, step by
step) and the cause it points to, finer than the paper's P / X / Y (`failure_mode`).

The evidence is ground truth gathered by the trial runner from the controller's events: where the
grasp was planned against the true wire, the correction the receiver's jaws needed when the
approach ended (before any policy step), each policy step (its axis, its size and sign, and the
correction needed along that axis just before it), the correction still needed when the jaws
closed, the verified grasp's checks, and how the controller ended the handover.

Causes, in the order they are tested (the first that holds):

- **lost before the grasp**: the handover failed before a grasp was planned (acquisition,
  presentation or positioning), or the giver no longer held the needle when it was planned.
- **approach refused**: the receiver's wrist could not take the approach or the descent.
- **presented out of reach**: the true wire lies farther than the correction can move the jaws
  from the planned grasp point (`failure_mode.planned_miss_m` above `max_correction_m`).
- **retry exhausted**: the verified grasp closed on nothing as many times as it may.
- **over the wire, not held**: the jaws closed within `ON_WIRE_M` of the wire along both axes
  yet the receiver did not hold the needle (closing above it, or losing it as the giver let go).
- **moved off the wire in the descent**: when the policies were done the jaws were within twice
  `ON_WIRE_M` of the wire along the axis that needed most at the close, and the descent onto it
  (along the approach) took them `ON_WIRE_M` or more further off.
- **pi_A wrong** (A the axis still needing most correction at the close): a step along A went
  away from the wire while the wire was at least `ON_WIRE_M` away along A.
- **pi_A never stepped**: no step along A, though the jaws needed `ON_WIRE_M` or more along it.
- **pi_A unsure short of the wire**: every step along A went the right way, and the ensemble was
  unsure at least once (a step of 0: the decaying step shrinks as on a reversal).
- **pi_A stopped short**: every step along A went the right way, the ensemble never unsure, and
  it stopped before the wire (its step decayed by reversals, or its reach ran out).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["CAUSES", "ON_WIRE_M", "CauseTable", "PolicyStep", "TrialEvidence", "cause_of", "cause_table"]

# The jaws are over the wire when the correction still needed is below this along an axis (m):
# half the LND's jaw width, less a margin.
ON_WIRE_M = 0.0005
CAUSES = (
    "lost before the grasp",
    "approach refused",
    "presented out of reach",
    "retry exhausted",
    "over the wire, not held",
    "moved off the wire in the descent",
    "pi_x wrong",
    "pi_x never stepped",
    "pi_x unsure short of the wire",
    "pi_x stopped short",
    "pi_y wrong",
    "pi_y never stepped",
    "pi_y unsure short of the wire",
    "pi_y stopped short",
)
_AXIS_INDEX = {"x": 0, "y": 1}


@dataclass(frozen=True)
class PolicyStep:
    """One corrective step: its axis (x or y), its size (m, signed: world +axis or -axis; 0: the
    ensemble unsure, nothing moved) and the correction needed along that axis just before it (m,
    signed; ground truth)."""

    axis: str
    step_m: float
    needed_m: float

    @property
    def wrong(self) -> bool:
        """Away from the wire while the wire was `ON_WIRE_M` or more away along the axis."""
        return abs(self.needed_m) >= ON_WIRE_M and self.step_m * self.needed_m < 0


@dataclass(frozen=True)
class TrialEvidence:
    """What the scorer saw in a trial's last handover (m, world axes): the phase and reason the
    controller ended it with; whether a grasp was planned and the needle was still held then;
    the planned point's miss of the true wire; the correction needed when the approach ended
    and when the jaws closed (x, y); each policy step; the verified grasp's checks; the bound on
    the correction; the receiver's true jaws less where its encoders put them when the approach
    ended (x, y, z: the arm's own error there); the correction needed when the policies were done,
    before the jaws went down onto the wire (x, y)."""

    phase: str | None
    reason: str
    planned: bool
    lost_at_plan: bool
    planned_miss_m: float | None
    needed_at_approach_m: tuple[float, float] | None
    needed_at_close_m: tuple[float, float] | None
    steps: tuple[PolicyStep, ...] = ()
    checks: tuple[str, ...] = ()
    max_correction_m: float = 0.004
    arm_error_m: tuple[float, float, float] | None = None
    needed_before_descent_m: tuple[float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_json(data: Mapping[str, Any]) -> TrialEvidence:
        fields = dict(data)
        fields["steps"] = tuple(PolicyStep(**s) for s in fields.get("steps", ()))
        fields["checks"] = tuple(fields.get("checks", ()))
        for key in ("needed_at_approach_m", "needed_at_close_m", "arm_error_m", "needed_before_descent_m"):
            if fields.get(key) is not None:
                fields[key] = tuple(fields[key])
        return TrialEvidence(**fields)

    def lines(self) -> list[str]:
        """The chain of evidence, a line per link (mm)."""

        def mm(v: tuple[float, float] | None) -> str:
            return "-" if v is None else f"x {1e3 * v[0]:+.2f}, y {1e3 * v[1]:+.2f} mm"

        out = [
            f"ended in {self.phase or '-'}: {self.reason or '-'}",
            "grasp planned: "
            + (
                "no"
                if not self.planned
                else "yes" + (" (the giver had lost it)" if self.lost_at_plan else "")
            ),
            "planned point to the true wire: "
            + ("-" if self.planned_miss_m is None else f"{1e3 * self.planned_miss_m:.2f} mm")
            + f" (reach {1e3 * self.max_correction_m:.1f} mm)",
            f"needed when the approach ended: {mm(self.needed_at_approach_m)}",
            "the arm's error there (true jaws less the encoders'): "
            + (
                "-"
                if self.arm_error_m is None
                else ", ".join(f"{a} {1e3 * v:+.2f}" for a, v in zip("xyz", self.arm_error_m, strict=True))
                + " mm"
            ),
        ]
        if self.steps:
            out.append(
                "steps: "
                + " ".join(
                    f"{s.axis}{'?' if s.step_m == 0 else '+' if s.step_m > 0 else '-'}"
                    f"{'!' if s.wrong else ''}({1e3 * s.needed_m:+.1f})"
                    for s in self.steps
                )
                + "  (! away from the wire, ? unsure; in brackets the mm needed before the step)"
            )
        out.append(f"needed before the descent: {mm(self.needed_before_descent_m)}")
        out.append(f"needed when the jaws closed: {mm(self.needed_at_close_m)}")
        out += [f"check {k + 1}: {c}" for k, c in enumerate(self.checks)]
        return out


def cause_of(e: TrialEvidence) -> str:
    """The cause a failed trial's evidence points to (one of `CAUSES`, see the module's doc)."""
    if not e.planned or e.lost_at_plan or e.phase in ("acquire", "present", "position"):
        return "lost before the grasp"
    if "refused the approach" in e.reason or "refused the descent" in e.reason:
        return "approach refused"
    if e.planned_miss_m is not None and e.planned_miss_m > e.max_correction_m:
        return "presented out of reach"
    if e.phase == "verify":
        return "retry exhausted"
    needed = e.needed_at_close_m
    if needed is None:
        return "lost before the grasp"
    if abs(needed[0]) < ON_WIRE_M and abs(needed[1]) < ON_WIRE_M:
        return "over the wire, not held"
    axis = "x" if abs(needed[0]) >= abs(needed[1]) else "y"
    before = e.needed_before_descent_m
    if before is not None:
        k = _AXIS_INDEX[axis]
        if abs(before[k]) < 2 * ON_WIRE_M and abs(needed[k]) - abs(before[k]) >= ON_WIRE_M:
            return "moved off the wire in the descent"
    along = [s for s in e.steps if s.axis == axis]
    if any(s.wrong for s in along):
        return f"pi_{axis} wrong"
    if not any(s.step_m for s in along):
        return f"pi_{axis} never stepped"
    if any(s.step_m == 0.0 for s in along):
        return f"pi_{axis} unsure short of the wire"
    return f"pi_{axis} stopped short"


@dataclass
class CauseTable:
    """Failed trials counted by cause, per direction (giver -> receiver)."""

    counts: dict[str, Counter[str]] = field(default_factory=dict)

    def add(self, direction: str, cause: str) -> None:
        self.counts.setdefault(direction, Counter())[cause] += 1

    def lines(self) -> list[str]:
        directions = sorted(self.counts)
        out = [
            "| cause | " + " | ".join(directions) + " | all |",
            "|---|" + "---|" * (len(directions) + 1),
        ]
        for cause in CAUSES:
            row = [self.counts[d][cause] for d in directions]
            if sum(row):
                out.append(f"| {cause} | " + " | ".join(str(n) for n in row) + f" | {sum(row)} |")
        totals = [sum(self.counts[d].values()) for d in directions]
        out.append("| all | " + " | ".join(str(n) for n in totals) + f" | {sum(totals)} |")
        return out


def cause_table(trials: Iterable[tuple[str, str]]) -> CauseTable:
    """The table of (direction, cause) pairs."""
    table = CauseTable()
    for direction, cause in trials:
        table.add(direction, cause)
    return table
