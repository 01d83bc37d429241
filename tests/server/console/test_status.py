"""How a job ended: the last job says so, and no progress line outlives its job."""

from houston.server.console.status import (
    JOB_DONE,
    JOB_STOPPED,
    CalibrationProgress,
    ConsoleStatus,
    Tally,
    job_ended,
)
from houston.server.console.tab_label import training_line
from houston.server.console.tab_run import calibration_markdown, tally_markdown
from houston.server.console.teaching import TrainingProgress


def test_a_job_that_ends_early_marks_every_open_progress_line():
    status = ConsoleStatus(
        training=TrainingProgress("PSM2", total=100, done=7),
        calibration=CalibrationProgress(planned=30, done=4),
        tally=Tally(planned=5, outcomes=(("c0", True),)),
    )
    ended = job_ended(status, "train", "failed: PSM2's pi_x has 6 labelled crops")
    assert ended.last_job == "train: failed: PSM2's pi_x has 6 labelled crops"
    assert ended.training.ended == ended.calibration.ended == ended.tally.ended
    assert training_line(ended.training) == (
        "training PSM2 failed: PSM2's pi_x has 6 labelled crops (after 7 of 100 member epochs)"
    )
    assert calibration_markdown(ended.calibration).endswith(
        "4 of 30 poses; failed: PSM2's pi_x has 6 labelled crops"
    )
    assert "1 of 5 done; failed" in tally_markdown(ended.tally)
    again = job_ended(ended, "run", JOB_STOPPED)  # what ended once keeps how it ended
    assert again.training.ended.startswith("failed") and again.last_job == "run: stopped"


def test_a_finished_job_leaves_its_complete_lines_alone():
    status = ConsoleStatus(
        calibration=CalibrationProgress(planned=2, done=2, lines=("wrote bench.toml",)),
        tally=Tally(planned=1, outcomes=(("c0", False),)),
    )
    ended = job_ended(status, "run", JOB_DONE)
    assert ended.last_job == "run: done"
    assert not ended.calibration.ended and not ended.tally.ended
    assert training_line(TrainingProgress("PSM1", total=4, done=1)) == "training PSM1: 1 of 4 member epochs"
