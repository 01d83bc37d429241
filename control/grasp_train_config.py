"""What `houston train grasp` is asked for (`GraspTrainConfig`), checked where it is made; the CLI
takes it as it is (its options are these fields, their help lines these docstrings). No torch
here: the CLI reads this before it imports torch."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

import tyro

from houston.control.crops import AXES
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.perception.onnx_session import check_threads

__all__ = ["GraspTrainConfig", "ensemble_jobs"]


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
