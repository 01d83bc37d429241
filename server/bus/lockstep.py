"""Lockstep over the bus: a simulator node paused (`houston sim --realtime-factor 0`) whose time
passes only when the controller's work says so, so that a trial over the bus repeats exactly.

A node in real time steps its world by the wall clock: when a command lands, how long a look
took, what else the machine was doing, all change the trial. Paused, the node steps only on
`sim/step`, and the controller's rig asks for exactly the time its work costs, as the in-process
simulator's does (`houston.sim.rig`): its clock (`LockstepClock`) steps the node for each look,
and its arms' `wait` (`LockstepArm`) steps the node until the arm is still. Each step returns
once every arm's state at the new instant is cached, and the node draws the encoders' noise for
the instant (`houston.sim.instant_noise`), so whoever else reads or subscribes (a recorder, the
console, a second client) changes nothing. For benches and tests of repeatability; a robot, and
the console, run in real time.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from houston.core.bench import BenchConfig
from houston.core.clock import SteppedClock, check_duration
from houston.core.interfaces import Arm, ArmWrapper, OperatingState
from houston.server.bus.local_rig import BusRig, connect_bus_rig, free_local_port, start_sim_node
from houston.server.bus.sim_control import BusSimControl
from houston.sim.look import Look

__all__ = ["LockstepArm", "LockstepClock", "LockstepSimControl", "lockstep_sim_rig"]


class LockstepClock(SteppedClock):
    """The clock of a paused simulator node (`houston.core.clock.Clock`): `elapse` steps it in
    whole physics steps of `dt_s` (s), the remainder carried to the next, as `SimClock` does."""

    def __init__(self, sim: BusSimControl, dt_s: float) -> None:
        super().__init__(sim.replied_time_s, dt_s, lambda steps: sim.step(steps * dt_s))


class LockstepArm(ArmWrapper):
    """An arm of a paused node: `wait` steps the node until the arm and its jaw are still (at
    most `timeout_s` of simulated time), as the in-process arm's does."""

    def __init__(self, arm: Arm, sim: BusSimControl) -> None:
        super().__init__(arm)
        self._sim = sim

    def wait(self, timeout_s: float = 10.0) -> bool:
        if self.operating_state() is not OperatingState.ENABLED:
            return False
        _, idle = self._sim.step(check_duration(timeout_s), until_idle=self.name)
        return idle


def lockstep_sim_rig(bench: BenchConfig, look: Look | None = None) -> BusRig:
    """A paused simulator node started on a free loopback port and a rig over the bus that steps
    it (`look` as `start_sim_node`)."""
    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = start_sim_node(endpoint, realtime_factor=0.0, look=look)
    bus_rig = connect_bus_rig(endpoint, bench, simulator=True, node=node)
    sim = bus_rig.rig.sim
    assert isinstance(sim, BusSimControl)  # a simulator rig always has its services
    arms = {name: LockstepArm(arm, sim) for name, arm in bus_rig.rig.arms.items()}
    clock = LockstepClock(sim, bench.world.physics_dt_s)
    rig = replace(bus_rig.rig, arms=arms, clock=clock, sim=LockstepSimControl(sim))
    return replace(bus_rig, rig=rig)


class LockstepSimControl:
    """A paused node's services: those of `BusSimControl`, with `settle` stepping the node (a
    paused node's clock would never reach the end of a settle that waits for it)."""

    def __init__(self, sim: BusSimControl) -> None:
        self._sim = sim

    def __getattr__(self, name: str) -> Any:
        return getattr(self._sim, name)

    def settle(self, duration_s: float) -> None:
        self._sim.step(check_duration(duration_s))
