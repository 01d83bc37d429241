"""What the console shows of its work, as frozen snapshots the control worker writes and the
view reads: the status panel (`ConsoleStatus`), a Run N or Run grid job's tally (`Tally`), a
registration's progress (`CalibrationProgress`), the servo iterations the plots draw
(`ServoSample`), and how a job ended (`job_ended`: every progress line it left says so)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from houston.server.console.teaching import TrainingProgress
from houston.server.stats import clopper_pearson

__all__ = [
    "JOB_DONE",
    "JOB_STOPPED",
    "CalibrationProgress",
    "ConsoleStatus",
    "ServoSample",
    "Tally",
    "job_ended",
]

# How a job ended, in `ConsoleStatus.last_job` and on the progress lines it left ("failed: REASON"
# otherwise).
JOB_DONE = "done"
JOB_STOPPED = "stopped"


@dataclass(frozen=True)
class ConsoleStatus:
    """What the status panel shows; `last_job`: the last job that ended and how ("train: failed:
    ...")."""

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
    last_job: str = ""


@dataclass(frozen=True)
class CalibrationProgress:
    """A registration's progress (poses done of planned, over every arm and camera) and, once
    done, what it printed (residuals per pose and in total, the change against the bench file);
    `ended`: how it ended when it ended before that ("stopped", "failed: ...")."""

    planned: int
    done: int = 0
    lines: tuple[str, ...] = ()
    ended: str = ""


@dataclass(frozen=True)
class Tally:
    """Progress of a Run N or Run grid job: trials planned and done, successes, and the outcome
    of each trial as (label, success), in order; `ended`: how it ended when it ended before the
    last trial ("stopped", "failed: ...")."""

    planned: int
    outcomes: tuple[tuple[str, bool], ...] = ()
    ended: str = ""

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


def job_ended(status: ConsoleStatus, name: str, how: str) -> ConsoleStatus:
    """`status` once job `name` ended `how` (JOB_DONE, JOB_STOPPED or "failed: REASON"): the last
    job says so, and so does every progress line still open (a training without its result, a
    registration without its lines, a tally short of its trials), so none outlives its job."""
    training, calibration, tally = status.training, status.calibration, status.tally
    if training is not None and training.result is None and not training.ended:
        training = replace(training, ended=how)
    if calibration is not None and not calibration.lines and not calibration.ended:
        calibration = replace(calibration, ended=how)
    if tally is not None and tally.done < tally.planned and not tally.ended:
        tally = replace(tally, ended=how)
    return replace(status, last_job=f"{name}: {how}", training=training, calibration=calibration, tally=tally)
