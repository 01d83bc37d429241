"""What `houston train grasp` is asked for (`GraspTrainConfig`), checked where it is made; the CLI
takes it as it is (its options are these fields, their help lines these docstrings). No torch
here: the CLI reads this before it imports torch."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Annotated

import tyro

from houston.control.crops import AXES
from houston.control.demos import DemoDataset
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.perception.onnx_session import check_threads

__all__ = [
    "MIN_TRAINING_SAMPLES",
    "GraspTrainConfig",
    "TooFewDemonstrations",
    "check_enough_samples",
    "ensemble_jobs",
]

# Fewest labelled crops (pairs, for the Shared baseline) an ensemble is trained on.
MIN_TRAINING_SAMPLES = 10


class TooFewDemonstrations(ConfigError):
    """An ensemble has fewer labelled crops than `MIN_TRAINING_SAMPLES`: `arm`, `axis`, how many
    it has (`have`) and needs (`need`), in the folders named by `where`."""

    def __init__(self, arm: str, axis: str, have: int, need: int, where: str) -> None:
        self.arm, self.axis, self.have, self.need = arm, axis, have, need
        super().__init__(
            f"only {have} demonstrations for {arm} {axis} in {where} (at least {need}); run `houston collect`"
        )


def check_enough_samples(
    datasets: Sequence[DemoDataset], jobs: Sequence[tuple[str, str]], where: str
) -> None:
    """Raise TooFewDemonstrations for the first (arm, axis) of `jobs` whose labelled crops over
    `datasets` (pairs for axis "xy") are fewer than MIN_TRAINING_SAMPLES; counted from the
    manifests, no crop read, so a training fails before it starts."""
    entries = [e for d in datasets for e in d.entries()]  # read once: a manifest checks each crop's file
    for arm, axis in jobs:
        if axis == "xy":
            have = sum(len(d.pairs(arm)) for d in datasets)
        else:
            have = sum(1 for e in entries if e["arm"] == arm and e["axis"] == axis)
        if have < MIN_TRAINING_SAMPLES:
            raise TooFewDemonstrations(arm, axis, have, MIN_TRAINING_SAMPLES, where)


def ensemble_jobs(shared: bool) -> list[tuple[str, str]]:
    """(arm, axis) of every ensemble to train, in order; axis "xy" is the Shared baseline."""
    jobs = [(arm, axis) for arm in ARM_NAMES for axis in AXES]
    return jobs + [(arm, "xy") for arm in ARM_NAMES] if shared else jobs


@dataclass(frozen=True)
class GraspTrainConfig:
    """Members per ensemble, epochs, batch size, peak learning rate (of a one-cycle schedule:
    warm up, then anneal to near zero), weight decay, held-out fraction of the demonstrations,
    network width, whether to mirror crops (see `mirror_batch`), seed, CPU threads, whether to
    train the Shared baseline, and which ensembles to train (names like `PSM1_x`, `PSM2_xy`;
    empty: all). The shipped ensembles' settings are in their manifests (`control/weights/`);
    docs/calibration.md says how the defaults were chosen."""

    seed: int = 0
    """random seed, an integer >= 0"""
    only: tuple[str, ...] = ()
    """ensembles to train, names ARM_AXIS (PSM1_x, PSM1_y, PSM1_xy, PSM2_x, ...); empty: all"""
    threads: int = 2
    """CPU threads for torch, 1..64"""
    epochs: Annotated[int, tyro.conf.arg(name="grasp-epochs")] = 10
    """epochs per ensemble member, >= 1"""
    members: tyro.conf.Suppress[int] = 5
    batch_size: tyro.conf.Suppress[int] = 32
    lr: tyro.conf.Suppress[float] = 3e-3
    weight_decay: tyro.conf.Suppress[float] = 1e-4
    val_fraction: tyro.conf.Suppress[float] = 0.15
    width: tyro.conf.Suppress[int] = 16
    mirror: tyro.conf.Suppress[bool] = True
    shared: tyro.conf.Suppress[bool] = True

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        check_threads(self.threads)
        if self.epochs < 1:
            raise ConfigError(f"--grasp-epochs must be >= 1, got {self.epochs}")
        if self.members < 1 or self.batch_size < 1:
            raise ConfigError("train grasp: members and batch_size must be >= 1")
        known = {f"{arm}_{axis}" for arm, axis in ensemble_jobs(shared=True)}
        if unknown := sorted(set(self.only) - known):
            raise ConfigError(f"--only: unknown ensembles {unknown}; expected some of {sorted(known)}")
        if not 0 < self.val_fraction < 1:
            raise ConfigError(f"train grasp: val_fraction must be in (0, 1), got {self.val_fraction}")
