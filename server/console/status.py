"""What the console shows of its work, as frozen snapshots the control worker writes and the
view reads: the status panel (`ConsoleStatus`), a Run N or Run grid job's tally (`Tally`), a
registration's progress (`CalibrationProgress`) and the servo iterations the plots draw
(`ServoSample`)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from houston.server.console.teaching import TrainingProgress
from houston.server.stats import clopper_pearson

__all__ = ["CalibrationProgress", "ConsoleStatus", "ServoSample", "Tally"]


@dataclass(frozen=True)
class ConsoleStatus:
    """What the status panel shows."""

    job: str | None = None
    phase: str = "idle"
    arm: str = ""
    iteration: int = 0
    update_size: float = float("nan")
    inliers: int = 0
    handovers: int = 0
    giver: str = "PSM1"
    method: str = "houston"
    needle_id: int = 1
    config_id: int | None = None
    last_failure: str = ""
    message: str = ""
    tally: Tally | None = None
    calibration: CalibrationProgress | None = None
    training: TrainingProgress | None = None
    grasp_weights: str = "shipped"


@dataclass(frozen=True)
class CalibrationProgress:
    """A registration's progress (poses done of planned, over every arm and camera) and, once
    done, what it printed (residuals per pose and in total, the change against the bench file)."""

    planned: int
    done: int = 0
    lines: tuple[str, ...] = ()


@dataclass(frozen=True)
class Tally:
    """Progress of a Run N or Run grid job: trials planned and done, successes, and the outcome
    of each trial as (label, success), in order."""

    planned: int
    outcomes: tuple[tuple[str, bool], ...] = ()

    @property
    def done(self) -> int:
        return len(self.outcomes)

    @property
    def successes(self) -> int:
        return sum(ok for _, ok in self.outcomes)

    def rate_with_interval(self) -> tuple[float, float, float]:
        """Success rate and its 95% Clopper-Pearson interval (fractions; nan before a trial)."""
        if not self.outcomes:
            return float("nan"), float("nan"), float("nan")
        lo, hi = clopper_pearson(self.successes, self.done)
        return self.successes / self.done, lo, hi

    def plus(self, label: str, success: bool) -> Tally:
        return replace(self, outcomes=(*self.outcomes, (label, success)))


@dataclass(frozen=True)
class ServoSample:
    """One servo iteration the controller reported: phase, arm, update size (rad or m) and
    RANSAC inliers (0 where the phase fits no circle)."""

    phase: str
    arm: str
    update_size: float
    inliers: int
