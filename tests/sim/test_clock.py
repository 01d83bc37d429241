"""The in-process simulator's clock: elapsing steps the world, exactly over many looks."""

import numpy as np
import pytest

from houston.core.clock import Clock
from houston.sim.arm import sim_arm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.clock import SimClock
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld


@pytest.fixture(scope="module")
def world():
    w = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    yield w
    w.close()


def test_the_sim_rig_carries_the_worlds_clock(world):
    rig = sim_rig(world)
    assert isinstance(rig.clock, SimClock) and isinstance(rig.clock, Clock)
    assert rig.clock.world is world


def test_elapse_advances_exactly_and_the_world_within_half_a_step(world):
    world.reset(0)
    clock = SimClock(world)
    look = 1 / 30 + 0.0268
    for k in range(1, 201):
        clock.elapse(look)
        assert clock.now_s() == pytest.approx(k * look, abs=1e-9)
        assert abs(world.time_s - k * look) <= world.dt_s / 2 + 1e-9
    clock.elapse(0.0)
    assert clock.now_s() == pytest.approx(200 * look, abs=1e-9)
    with pytest.raises(ValueError):
        clock.elapse(-0.01)


def test_arms_keep_moving_while_time_is_elapsed(world):
    world.reset(0)
    arm = sim_arm(world, "PSM1")
    clock = SimClock(world)
    start = arm.setpoint_jp()
    goal = start.copy()
    goal[0] += 0.05
    assert arm.move_jp(goal).accepted
    clock.elapse(1.0)  # longer than the 0.36 s the move takes
    np.testing.assert_allclose(arm.setpoint_jp(), goal)
    assert not arm.is_moving()


def test_a_reset_world_starts_the_clock_afresh(world):
    world.reset(0)
    clock = SimClock(world)
    clock.elapse(0.5 + world.dt_s / 3)  # leaves a fraction of a step owed
    world.reset(1)
    assert clock.now_s() == 0.0
