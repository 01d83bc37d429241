"""Joint motion never exceeds the velocity limits and arrives."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from houston.sim.motion import JointMotion

LIMITS = np.array([1.0, 1.0, 0.1, 3.0, 3.0, 3.0])


@pytest.mark.slow
@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=6, max_size=6), st.floats(1e-3, 0.05))
def test_speed_is_limited_and_goal_reached(goal, dt):
    motion = JointMotion(np.zeros(6), LIMITS)
    motion.set_goal(np.array(goal))
    expected_time = motion.remaining_time_s()
    t = 0.0
    while motion.moving:
        before = motion.q.copy()
        motion.step(dt)
        assert np.all(np.abs(motion.q - before) <= LIMITS * dt * (1 + 1e-9) + 1e-15)
        t += dt
        assert t < expected_time + 2 * dt
    np.testing.assert_array_equal(motion.q, goal)


def test_joints_arrive_together():
    motion = JointMotion(np.zeros(6), LIMITS)
    motion.set_goal(np.array([1.0, 0.1, 0.0, 0.0, 0.0, 0.0]))
    motion.step(0.5)
    np.testing.assert_allclose(motion.q[:2], [0.5, 0.05])
