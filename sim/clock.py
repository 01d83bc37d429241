"""`SimClock`: the in-process simulator's clock (`houston.core.clock.Clock`).

Its time is the world's simulated time, and `elapse` steps the world for the duration given,
so arms keep moving or settling and a free needle keeps falling meanwhile, as they would while
a robot's cameras and perception are busy. The world steps in whole physics steps, the
remainder carried to the next look (`houston.core.clock.SteppedClock`).
"""

from __future__ import annotations

from houston.core.clock import SteppedClock
from houston.sim.world import SimWorld

__all__ = ["SimClock"]


class SimClock(SteppedClock):
    """The clock of a SimWorld in this process."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        super().__init__(lambda: world.time_s, world.dt_s, world.step)
