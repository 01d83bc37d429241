"""The console's teaching loop after labelling: train the receiving arm's pi_x and pi_y from the
demonstrations so far (`houston train grasp --only ARM_x ARM_y` underneath), into a new folder of
grasp policies that carries every other ensemble over from the folder in use, and compare the new
ensembles' held-out accuracy with the current ones'. Putting them to work is the session's
(`HeadlessConsole.use_weights`), between handovers."""

from __future__ import annotations

import importlib.util
import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from houston.control.crops import AXES
from houston.control.demos import DemoDataset
from houston.control.grasp_net import copy_ensemble, ensemble_files
from houston.control.grasp_train_config import (
    GraspTrainConfig,
    TooFewDemonstrations,
    check_enough_samples,
    ensemble_jobs,
)
from houston.core.errors import ConfigError

__all__ = [
    "TrainedPolicies",
    "TrainingProgress",
    "held_out_accuracy",
    "next_weights_folder",
    "too_few_labels",
    "train_receiver",
]


@dataclass(frozen=True)
class TrainedPolicies:
    """A training's result: the folder of grasp policies it wrote, the arm trained, and per axis
    the new ensemble's held-out accuracy beside the one in use (None where its manifest has none)."""

    folder: Path
    arm: str
    new_accuracy: dict[str, float | None]
    current_accuracy: dict[str, float | None]

    def lines(self) -> list[str]:
        out = [f"{self.arm}: new grasp policies in {self.folder}"]
        for axis in AXES:
            new, old = self.new_accuracy.get(axis), self.current_accuracy.get(axis)
            out.append(f"pi_{axis}: held-out accuracy {_fraction(new)} (in use: {_fraction(old)})")
        return out


def _fraction(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


@dataclass(frozen=True)
class TrainingProgress:
    """A training's progress: the arm, member epochs done of planned, once done its result, and
    how it ended when it ended otherwise ("stopped ...", "failed: ...")."""

    arm: str
    total: int
    done: int = 0
    result: TrainedPolicies | None = None
    ended: str = ""


def too_few_labels(error: TooFewDemonstrations) -> ConfigError:
    """The training's refusal in the operator's terms: which arm and axis, how many labels it has
    and how many more to label on the Label tab."""
    more = error.need - error.have
    return ConfigError(
        f"{error.arm}'s pi_{error.axis} has {error.have} labelled crops and Train needs "
        f"{error.need}: label {more} more along {error.axis} on the Label tab (Position, then the "
        "arrows), then Train"
    )


def held_out_accuracy(folder: Path | None, arm: str, axis: str) -> float | None:
    """The held-out accuracy in an ensemble's manifest (`folder` none: the shipped ones)."""
    manifest = ensemble_files(folder, arm, axis)[1]
    if not manifest.is_file():
        return None
    value = json.loads(manifest.read_text()).get("val_accuracy")
    return None if value is None else float(value)


def next_weights_folder(root: Path) -> Path:
    """The next free `root`/NNNN (0000 first)."""
    taken = [int(p.name) for p in root.glob("[0-9][0-9][0-9][0-9]") if p.is_dir()] if root.is_dir() else []
    return root / f"{max(taken, default=-1) + 1:04d}"


def _carry_over(current: Path | None, out: Path) -> None:
    """Copy every ensemble (checkpoint and the files beside it) of the folder in use into `out`."""
    out.mkdir(parents=True)
    for arm, axis in ensemble_jobs(shared=True):  # every ensemble a folder holds, Shared's too
        copy_ensemble(current, out, arm, axis)


def train_receiver(
    demos: Path,
    root: Path,
    current: Path | None,
    arm: str,
    cfg: GraspTrainConfig,
    on_epoch: Callable[[int, int], None] | None = None,
) -> TrainedPolicies:
    """Train `arm`'s pi_x and pi_y on the demonstrations in `demos` into the next folder under
    `root`, which first gets a copy of every ensemble of `current` (the folder in use; none: the
    shipped); `on_epoch(done, total)` as `train_grasp`'s. ConfigError without torch or, before
    anything is written, with too few labelled crops (saying how many more to label)."""
    try:
        check_enough_samples([DemoDataset(demos)], [(arm, axis) for axis in AXES], str(demos))
    except TooFewDemonstrations as exc:
        raise too_few_labels(exc) from None
    if importlib.util.find_spec("torch") is None:
        raise ConfigError('training needs torch (the train extra): pip install -e ".[train]"')
    from houston.control.train_grasp import train_grasp

    out = next_weights_folder(root)
    _carry_over(current, out)
    try:
        manifests = train_grasp(
            demos, out, replace(cfg, only=tuple(f"{arm}_{axis}" for axis in AXES)), False, on_epoch
        )
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return TrainedPolicies(
        out,
        arm,
        {axis: manifests[f"{arm}_{axis}"]["val_accuracy"] for axis in AXES},
        {axis: held_out_accuracy(current, arm, axis) for axis in AXES},
    )
