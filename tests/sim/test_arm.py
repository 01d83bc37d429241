"""The simulated arm behind the safety layer: the arm interface, refusals and velocity limits."""

import numpy as np
import pytest

from houston.core.interfaces import Arm
from houston.core.transforms import make_T
from houston.sim.arm import sim_arm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.jaw_encoder import JawEncoderConfig
from houston.sim.world import SimOptions, SimWorld


@pytest.fixture
def arm():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(0)
    yield sim_arm(world, "PSM2")
    world.close()


def test_sim_arm_implements_the_arm_interface(arm):
    assert isinstance(arm, Arm)


@pytest.mark.parametrize("bad", [np.full(6, np.nan), np.array([0, 0, 0.5, 0, 0, 0]), np.zeros(3), "x"])
def test_bad_joint_commands_are_refused_and_not_executed(arm, bad):
    before = arm.goal_jp()
    result = arm.move_jp(bad)
    assert not result.accepted and result.reason
    assert arm.rejected["move_jp"] == 1
    np.testing.assert_array_equal(arm.goal_jp(), before)


def test_servo_jump_is_refused(arm):
    q = arm.setpoint_jp()
    q[0] += 0.3
    result = arm.servo_jp(q)
    assert not result.accepted and "servo step bound" in result.reason
    q[0] -= 0.28
    assert arm.servo_jp(q).accepted


def test_move_respects_velocity_limits(arm):
    start = arm.setpoint_jp()
    goal = start + np.array([0.3, -0.2, 0.02, 1.0, 0.5, -0.5])
    t0 = arm.world.time_s
    assert arm.move_jp(goal).accepted
    assert arm.wait()
    elapsed = arm.world.time_s - t0
    assert elapsed >= np.max(np.abs(goal - start) / arm.world.kinematics.velocity_limit) - 1e-9
    np.testing.assert_allclose(arm.measured_jp(), goal)


def test_move_cp_reaches_the_pose_and_unreachable_poses_are_refused(arm):
    target = arm.measured_cp() @ make_T(p=np.array([0.005, -0.004, 0.01]))
    assert arm.move_cp(target).accepted
    arm.wait()
    np.testing.assert_allclose(arm.measured_cp(), target, atol=1e-4)
    far = target.copy()
    far[2, 3] += 1.0
    result = arm.move_cp(far)
    assert not result.accepted and "outside the workspace" in result.reason
    beyond_reach = make_T(np.diag([1.0, -1.0, -1.0]) @ target[:3, :3], np.array([-0.14, 0.14, 0.005]))
    result = arm.move_cp(beyond_reach)
    assert not result.accepted and "unreachable" in result.reason
    nan = target.copy()
    nan[0, 3] = np.inf
    assert not arm.servo_cp(nan).accepted


def test_jaw_commands(arm):
    assert not arm.jaw_move(np.nan).accepted
    assert not arm.jaw_move(5.0).accepted
    assert arm.jaw_move(0.2).accepted
    arm.wait()
    encoder = JawEncoderConfig()
    assert arm.jaw_measured() == pytest.approx(0.2, abs=encoder.max_offset_rad + 4 * encoder.noise_std_rad)
