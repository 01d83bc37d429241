"""The stop request: motion halts at once and holds; no new command goes out; the handover ends."""

import threading

import numpy as np
import pytest

from houston.control.methods import build_controller
from houston.control.stop import StoppableArm, StopSignal
from houston.core.errors import Stopped
from houston.core.interfaces import Arm
from houston.sim.arm import SimArm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld


@pytest.fixture
def world():
    w = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    w.reset(0)
    yield w
    w.close()


def test_a_wrapped_arm_is_still_an_arm(world):
    assert isinstance(StoppableArm(SimArm(world, "PSM1"), StopSignal()), Arm)


def test_stop_during_a_wait_halts_within_one_poll_and_holds(world):
    signal = StopSignal()
    arm = StoppableArm(SimArm(world, "PSM1"), signal, poll_s=0.05)
    start = arm.measured_jp()
    goal = start.copy()
    goal[0] += 0.5
    assert arm.move_jp(goal).accepted
    t0 = world.time_s
    world.step(12)  # part of the way
    signal.request()
    with pytest.raises(Stopped):
        arm.wait(10.0)
    assert world.time_s - t0 < 0.1
    held = arm.setpoint_jp()
    assert start[0] < held[0] < goal[0] - 0.3
    world.step(240)
    np.testing.assert_allclose(arm.setpoint_jp(), held)


def test_no_command_goes_out_after_a_stop(world):
    signal = StopSignal()
    inner = SimArm(world, "PSM1")
    arm = StoppableArm(inner, signal)
    signal.request()
    before = inner.goal_jp()
    with pytest.raises(Stopped):
        arm.move_cp(arm.measured_cp())
    with pytest.raises(Stopped):
        arm.jaw_move(0.0)
    np.testing.assert_array_equal(inner.goal_jp(), before)
    signal.clear()
    assert arm.move_jp(before).accepted


def test_a_stop_from_another_thread_ends_the_handover_as_stopped():
    world = SimWorld()
    world.reset(3, seed=3)
    seen = []
    controller = None

    def on_event(e):
        seen.append(e.phase)
        if e.phase == "present":
            threading.Thread(target=controller.request_stop).start()

    controller = build_controller(sim_rig(world), "open_loop", world.needle.radius_m, on_event=on_event)
    result = controller.handover("PSM1")
    assert (result.success, result.phase) == (False, "stopped")
    assert seen[-1] == "stopped" and "grasp" not in seen and "close" not in seen
    q = {n: world.arms[n].motion.q.copy() for n in world.arms}
    world.step(240)
    for n in world.arms:
        np.testing.assert_allclose(world.arms[n].motion.q, q[n])
    assert controller.run("PSM1") == []
    world.close()
