"""The rig: what a controller is given to work with — two arms, the cameras (and a depth camera
where there is one), the bench they stand on, the clock its looks are counted on — and, on a
simulator only, its services (reset, ground truth) behind one interface, for the scorer, the
runner, demonstration generation and the registration's plate. The controller never reads the
services."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.calibration_target import CharucoTarget
from houston.core.clock import Clock
from houston.core.interfaces import Arm, Camera, DepthCamera
from houston.core.psm import PsmKinematics

__all__ = ["GroundTruth", "Rig", "SimControl"]


@dataclass(frozen=True)
class GroundTruth:
    """What really is: who holds the needle, the needle's and tools' true poses (4, 4, world)."""

    holders: tuple[str, ...]
    T_world_needle: np.ndarray
    T_world_tool: dict[str, np.ndarray]
    sim_time_s: float
    config_id: int
    needle_id: int


@runtime_checkable
class SimControl(Protocol):
    """Services only a simulator offers."""

    def reset(self, config_id: int, needle_id: int = 1, seed: int = 0, giver: str = "PSM1") -> None:
        """Start a trial in configuration `config_id` with `giver` holding needle `needle_id`."""
        ...

    def ground_truth(self) -> GroundTruth:
        """The simulator's ground truth now (for scoring only)."""
        ...

    def settle(self, duration_s: float) -> None:
        """Let `duration_s` of simulated time pass with no new commands."""
        ...

    def hold_plate(self, arm: str, target: CharucoTarget) -> None:
        """Put the calibration plate printed with `target` into `arm`'s jaws (its nominal grip),
        as a person clamps it on a robot; any plate held before is taken away."""
        ...

    def release_plate(self) -> None:
        """Take the calibration plate away (nothing if none is held)."""
        ...


@dataclass(frozen=True)
class Rig:
    """Arms and cameras by name (`PSM1`, `PSM2`; `stereo_left`, `stereo_right`, `overhead`),
    the stereo camera's depth if it has one, the bench, the simulator's services (None on a
    robot), and the clock that perception's time is counted on (`houston.core.clock`): None
    where time passes by itself (a robot, a simulator node running in real time), so looks
    add nothing; the in-process simulator's, whose looks step the world."""

    arms: Mapping[str, Arm]
    cameras: Mapping[str, Camera]
    bench: BenchConfig
    kinematics: PsmKinematics = field(default_factory=PsmKinematics)
    depth: DepthCamera | None = None
    sim: SimControl | None = None
    clock: Clock | None = None

    def home_jp(self) -> dict[str, np.ndarray]:
        """Each arm's home joints (6,) from the bench."""
        return {name: np.asarray(self.bench.arm(name).home_jp, dtype=float) for name in self.arms}
