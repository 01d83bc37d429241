"""Simulator-only services — reset, ground truth, time — behind one interface.

The scorer, the trial runner and demonstration generation use these; the controller never
does. Implemented in process (`InProcessSimControl`) and over the bus (`BusSimControl`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from houston.sim.world import SimWorld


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


class InProcessSimControl:
    """SimControl on a SimWorld in this process."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def reset(self, config_id: int, needle_id: int = 1, seed: int = 0, giver: str = "PSM1") -> None:
        self.world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)

    def ground_truth(self) -> GroundTruth:
        w = self.world
        assert w.configuration is not None, "reset the simulator first"
        return GroundTruth(
            tuple(w.holders),
            w.T_world_needle(),
            {name: w.T_world_tool_true(name) for name in w.arms},
            w.time_s,
            w.configuration.config_id,
            w.needle_id,
        )

    def settle(self, duration_s: float) -> None:
        self.world.run_until(lambda: False, duration_s)
