"""The last full needle estimate, carried along by the holder's measured motion."""

from types import SimpleNamespace

import numpy as np

from houston.control.needle_track import TrackingObserver, seen
from houston.core.needle_state import NeedleState
from houston.core.transforms import make_T, rot_z


def _state(inliers, center=(0.01, 0.02, 0.03)):
    return NeedleState(
        inliers >= 20,
        "" if inliers >= 20 else f"{inliers} RANSAC inliers, fewer than 20",
        np.array(center),
        np.array([0.0, 0.0, 1.0]),
        np.array(center) + np.array([0.012, 0.0, 0.0]),
        inliers,
        frame_id="world",
        cloud=np.array([center]),
        inlier_mask=np.array([True]),
    )


class _Script:
    radius_m = 0.012

    def __init__(self, states):
        self.states = list(states)

    def observe(self, holder):
        return self.states.pop(0)


def test_the_last_full_view_moves_with_the_holder_and_marginal_views_do_not_replace_it():
    arm = SimpleNamespace(name="PSM1", T=make_T(p=np.array([0.0, 0.0, 0.05])))
    arm.measured_cp = lambda: arm.T
    tracker = TrackingObserver(_Script([_state(30), _state(12, center=(0.5, 0.5, 0.5))]))
    assert tracker.carried(arm) is None
    assert seen(tracker.observe(arm))
    motion = make_T(rot_z(np.pi / 2), np.array([0.001, 0.0, 0.0]))
    arm.T = motion @ arm.T
    assert not seen(tracker.observe(arm))
    carried = tracker.carried(arm)
    expected = motion[:3, :3] @ [0.01, 0.02, 0.03] + motion[:3, 3]
    np.testing.assert_allclose(carried.center, expected, atol=1e-12)
    np.testing.assert_allclose(carried.tip - carried.center, [0.0, 0.012, 0.0], atol=1e-12)
    assert carried.found and "carried" in carried.reason and carried.inliers == 30
    tracker.forget()
    assert tracker.carried(arm) is None


def test_states_are_remembered_per_arm():
    a = SimpleNamespace(name="PSM1", measured_cp=lambda: np.eye(4))
    b = SimpleNamespace(name="PSM2", measured_cp=lambda: np.eye(4))
    tracker = TrackingObserver(_Script([_state(25)]))
    tracker.observe(a)
    assert tracker.carried(b) is None and tracker.carried(a) is not None
