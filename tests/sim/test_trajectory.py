"""Moves follow the dVRK's trajectory generator: velocity- and acceleration-limited, joints
arriving together on a straight joint-space line, timed as the trapezoidal profile says."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from houston.core.errors import ConfigError
from houston.core.tool import LND_JAW
from houston.sim.arm import sim_arm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.motion import DVRK_PSM_TRAJECTORY, JointMotion, TrajectoryLimits
from houston.sim.world import SimOptions, SimWorld

V = np.array(DVRK_PSM_TRAJECTORY.velocity)
A = np.array(DVRK_PSM_TRAJECTORY.acceleration)
DT = 1 / 240


def profile_time(length: float, v_max: float, a: float) -> float:
    """Rest-to-rest time of a trapezoidal (or triangular) profile over `length`."""
    if length >= v_max * v_max / a:
        return length / v_max + v_max / a
    return 2 * np.sqrt(length / a)


def run(motion: JointMotion, dt: float = DT) -> tuple[float, list[np.ndarray]]:
    t, path = 0.0, [motion.q.copy()]
    while motion.moving:
        motion.step(dt)
        path.append(motion.q.copy())
        t += dt
        assert t < 60
    return t, path


def test_the_limits_are_the_dvrk_psms():
    assert DVRK_PSM_TRAJECTORY.velocity[:3] == pytest.approx((np.deg2rad(90), np.deg2rad(90), 0.2))
    assert DVRK_PSM_TRAJECTORY.velocity[3:] == pytest.approx((np.deg2rad(1080),) * 3)
    assert DVRK_PSM_TRAJECTORY.acceleration[:3] == pytest.approx((np.deg2rad(90), np.deg2rad(90), 0.2))
    assert DVRK_PSM_TRAJECTORY.acceleration[3:] == pytest.approx((np.deg2rad(720),) * 3)
    assert DVRK_PSM_TRAJECTORY.jaw_velocity == pytest.approx(np.deg2rad(1080))
    assert SimOptions().trajectory == DVRK_PSM_TRAJECTORY


@pytest.mark.parametrize(
    "kwargs",
    [{"velocity": (1.0,) * 5}, {"acceleration": (1.0, 1.0, 0.0, 1.0, 1.0, 1.0)}, {"jaw_velocity": -1.0}],
)
def test_bad_trajectory_limits_are_refused(kwargs):
    with pytest.raises(ConfigError, match="trajectory"):
        TrajectoryLimits(**kwargs)


@pytest.mark.parametrize("joint, distance", [(0, 0.3), (0, 2.5), (2, 0.01), (2, 0.23), (3, 1.0), (4, 0.02)])
def test_a_single_joint_move_takes_the_trapezoidal_profiles_time(joint, distance):
    motion = JointMotion(np.zeros(6), V, A)
    goal = np.zeros(6)
    goal[joint] = distance
    motion.set_goal(goal)
    expected = profile_time(distance, V[joint], A[joint])
    assert motion.remaining_time_s() == pytest.approx(expected, rel=1e-9)
    t, _ = run(motion)
    assert expected <= t + 1e-9 <= expected + DT + 2e-9
    np.testing.assert_array_equal(motion.q, goal)


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.5, 1.5), min_size=6, max_size=6))
def test_speeds_and_accelerations_are_limited_and_the_path_is_a_line(goal):
    goal = np.array(goal)
    goal[2] = goal[2] / 10  # metres of insertion
    motion = JointMotion(np.zeros(6), V, A)
    motion.set_goal(goal)
    _, path = run(motion)
    q = np.array(path)
    velocity = np.diff(q, axis=0) / DT
    assert np.all(np.abs(velocity) <= V * (1 + 1e-9) + 1e-12)
    # speeding up is bounded by the limits; the last step may stop within two steps' braking
    accel = np.diff(velocity[:-1], axis=0) / DT
    assert np.all(np.abs(accel) <= 1.05 * A + 1e-9)
    if np.linalg.norm(goal) > 0:
        along = q @ goal / (goal @ goal)
        np.testing.assert_allclose(q, np.outer(along, goal), atol=1e-9)
        assert np.all(np.diff(along) >= -1e-12)
    np.testing.assert_array_equal(q[-1], goal)


def test_a_new_goal_keeps_the_velocity_toward_it_and_a_stop_is_a_stop():
    motion = JointMotion(np.zeros(6), V, A)
    motion.set_goal(np.array([1.0, 0, 0, 0, 0, 0]))
    for _ in range(60):
        motion.step(DT)
    speed = motion.velocity()[0]
    assert speed == pytest.approx(A[0] * 60 * DT, rel=1e-6)
    motion.set_goal(np.array([2.0, 0, 0, 0, 0, 0]))  # further along: keeps going
    assert motion.velocity()[0] == pytest.approx(speed)
    motion.set_goal(np.array([-1.0, 0, 0, 0, 0, 0]))  # turned back: starts from rest
    assert np.all(motion.velocity() == 0)
    motion.step(DT)
    motion.set_goal(motion.q.copy())  # hold
    assert not motion.moving and np.all(motion.velocity() == 0)


def test_a_position_changed_from_outside_is_where_the_next_step_starts():
    jaw = JointMotion(np.array([1.0]), np.array([V[3]]), np.array([A[3]]))
    jaw.set_goal(np.array([-0.35]))
    for _ in range(240):
        jaw.step(DT)
        jaw.q[0] = max(jaw.q[0], 0.2)  # the wire stops the jaws
    assert jaw.q[0] == 0.2 and jaw.moving


def test_without_acceleration_limits_a_motion_runs_at_its_velocity_limits():
    motion = JointMotion(np.zeros(6), V)
    motion.set_goal(np.array([0.3, 0, 0, 0, 0, 0]))
    assert motion.remaining_time_s() == pytest.approx(0.3 / V[0])
    motion.step(0.1)
    assert motion.q[0] == pytest.approx(0.1 * V[0])


def test_the_simulated_arm_moves_on_the_dvrk_profile():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    try:
        world.reset(0)
        arm = sim_arm(world, "PSM2")
        start = arm.setpoint_jp()
        goal = start + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0])
        t0 = world.time_s
        assert arm.move_jp(goal).accepted and arm.wait()
        assert world.time_s - t0 == pytest.approx(profile_time(0.3, V[0], A[0]), abs=2 * world.dt_s)
        t0 = world.time_s
        assert arm.jaw_move(LND_JAW.closed_rad).accepted and arm.wait()  # PSM2 holds nothing
        expected = profile_time(
            LND_JAW.open_rad - LND_JAW.closed_rad,
            DVRK_PSM_TRAJECTORY.jaw_velocity,
            DVRK_PSM_TRAJECTORY.jaw_acceleration,
        )
        assert world.time_s - t0 == pytest.approx(expected, abs=2 * world.dt_s)
    finally:
        world.close()
