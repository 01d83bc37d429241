"""`SimClock`: the in-process simulator's clock (`houston.core.clock.Clock`).

Its time is the world's simulated time, and `elapse` steps the world for the duration given,
so arms keep moving or settling and a free needle keeps falling meanwhile, as they would while
a robot's cameras and perception are busy. The world steps in whole physics steps; the clock
rounds each duration to the nearest number of them and carries the remainder to the next, so
`now_s` advances by exactly what was elapsed and the world's time stays within half a step of
it, with no drift over many looks.
"""

from __future__ import annotations

import math

from houston.core.clock import check_duration
from houston.sim.world import SimWorld

__all__ = ["SimClock"]


class SimClock:
    """The clock of a SimWorld in this process."""

    def __init__(self, world: SimWorld) -> None:
        self.world = world
        self._owed_s = 0.0  # elapsed but not yet stepped: in [-dt/2, dt/2)
        self._seen_s = world.time_s

    def _sync(self) -> None:
        if self.world.time_s < self._seen_s:  # the world was reset: a new trial's time
            self._owed_s = 0.0
        self._seen_s = self.world.time_s

    def now_s(self) -> float:
        self._sync()
        return self.world.time_s + self._owed_s

    def elapse(self, duration_s: float) -> None:
        self._sync()
        self._owed_s += check_duration(duration_s)
        steps = math.floor(self._owed_s / self.world.dt_s + 0.5)
        if steps > 0:
            before = self.world.time_s
            self.world.step(steps)
            self._owed_s -= self.world.time_s - before
        self._seen_s = self.world.time_s
