"""Simulator-only services — reset, ground truth, time, the calibration plate — in process
(`houston.core.rig.SimControl`).

The scorer, the trial runner and demonstration generation use these; the controller never
does. Implemented in process (`InProcessSimControl`) and over the bus (`BusSimControl`).
"""

from __future__ import annotations

from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.rig import GroundTruth
from houston.sim.world import SimWorld

__all__ = ["InProcessSimControl"]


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

    def hold_plate(self, arm: str, target: CharucoTarget) -> None:
        self.world.hold_plate(arm, target, nominal_T_tool_target(target))

    def release_plate(self) -> None:
        self.world.release_plate()
