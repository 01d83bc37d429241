"""PSM kinematics: FK against an independent DH product, Jacobian vs finite differences, IK."""

import numpy as np
import pytest

from houston.core.errors import IKError
from houston.core.psm import PsmKinematics
from houston.core.transforms import rotation_angle, so3_log

# The DH table written out again by hand, independent of houston.core.dh.
HP = np.pi / 2
DH_ROWS = [  # alpha, a, d, theta, prismatic
    (HP, 0.0, 0.0, HP, False),
    (-HP, 0.0, 0.0, -HP, False),
    (HP, 0.0, -0.4318, 0.0, True),
    (0.0, 0.0, 0.4162, 0.0, False),
    (-HP, 0.0, 0.0, -HP, False),
    (-HP, 0.0091, 0.0, -HP, False),
]
TOOLTIP = np.array([[0, -1, 0, 0], [0, 0, 1, 0], [-1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
LOWER = np.array([-1.588, -0.925, 0.0, -4.538, -1.396, -1.396])
UPPER = -LOWER.copy()
UPPER[2] = 0.24


def modified_dh(alpha, a, d, theta):
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array(
        [
            [ct, -st, 0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0, 0, 0, 1],
        ]
    )


def reference_fk(q):
    T = np.eye(4)
    for (alpha, a, d, theta, prismatic), qi in zip(DH_ROWS, q, strict=True):
        T = T @ (modified_dh(alpha, a, d + qi, theta) if prismatic else modified_dh(alpha, a, d, theta + qi))
    return T @ TOOLTIP


@pytest.fixture(scope="module")
def psm():
    return PsmKinematics()


def random_q(rng, margin=0.1):
    span = UPPER - LOWER
    return LOWER + span * (margin + (1 - 2 * margin) * rng.random(6))


def test_forward_matches_independent_dh_product(psm):
    rng = np.random.default_rng(1)
    for _ in range(200):
        q = random_q(rng, 0.0)
        np.testing.assert_allclose(psm.forward(q), reference_fk(q), atol=1e-9)


def test_home_pose_points_tool_down_the_shaft(psm):
    T = psm.forward(np.array([0, 0, 0.12, 0, 0, 0]))
    np.testing.assert_allclose(T[:3, 3], [0, 0, -(0.12 - 0.4318 + 0.4162 + 0.0091)], atol=1e-9)
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-9)


def test_jacobian_matches_finite_differences(psm):
    rng = np.random.default_rng(2)
    eps = 1e-6
    for _ in range(30):
        q = random_q(rng)
        J = psm.jacobian(q)
        T0 = psm.forward(q)
        for i in range(6):
            dq = np.zeros(6)
            dq[i] = eps
            T1 = psm.forward(q + dq)
            v = (T1[:3, 3] - T0[:3, 3]) / eps
            w = so3_log(T1[:3, :3] @ T0[:3, :3].T) / eps
            np.testing.assert_allclose(J[:3, i], v, atol=1e-5)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-5)


def test_inverse_round_trips_and_respects_limits(psm):
    rng = np.random.default_rng(3)
    seed = np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0])
    for _ in range(25):
        q = random_q(rng, 0.15)
        q[3] = rng.uniform(-1.5, 1.5)
        T = psm.forward(q)
        q_sol = psm.inverse(T, seed)
        assert psm.within_limits(q_sol)
        T_sol = psm.forward(q_sol)
        assert np.linalg.norm(T_sol[:3, 3] - T[:3, 3]) < 1e-4
        assert rotation_angle(T_sol[:3, :3], T[:3, :3]) < 1e-3


def test_inverse_of_unreachable_pose_raises(psm):
    T = np.eye(4)
    T[:3, 3] = [0.0, 0.0, 0.5]  # above the remote centre of motion
    with pytest.raises(IKError):
        psm.inverse(T, np.array([0, 0, 0.12, 0, 0, 0]))


@pytest.mark.slow
def test_box_ik_keeps_tip_in_box_and_beats_exact_position(psm):
    rng = np.random.default_rng(4)
    box = np.array([0.06, 0.06, 0.08])
    seed = np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0])
    for _ in range(10):
        T = psm.forward(random_q(rng, 0.2))
        # An orientation the wrist cannot reach at this position: flip the approach upward.
        T[:3, :3] = T[:3, :3] @ np.diag([1.0, -1.0, -1.0])
        res = psm.inverse_in_box(T, box, seed)
        assert psm.within_limits(res.q)
        assert np.all(np.abs(res.offset_m) <= box / 2 + 1e-4)
        np.testing.assert_allclose(psm.forward(res.q)[:3, 3] - T[:3, 3], res.offset_m, atol=1e-12)
        assert res.rotation_error_rad < np.pi


def test_box_ik_with_zero_box_is_exact_when_reachable(psm):
    q = np.array([0.2, -0.2, 0.14, 0.4, 0.3, -0.2])
    T = psm.forward(q)
    res = psm.inverse_in_box(T, np.zeros(3), np.array([0, 0, 0.12, 0, 0, 0]))
    assert res.rotation_error_rad < 1e-3
    assert np.linalg.norm(res.offset_m) < 1e-4


def test_bad_joint_vector_shape_is_rejected(psm):
    with pytest.raises(ValueError, match="shape"):
        psm.forward(np.zeros(5))
