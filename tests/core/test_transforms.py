"""Rotation and quaternion helpers: round trips, gimbal lock, exp/log."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from houston.core.transforms import (
    R_to_quat_xyzw,
    R_to_rpy,
    inv_T,
    look_at_R,
    make_T,
    quat_xyzw_to_R,
    rpy_to_R,
    so3_exp,
    so3_log,
    wxyz_to_xyzw,
    xyzw_to_wxyz,
)

angles = st.floats(-np.pi, np.pi, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(angles, st.floats(-1.5, 1.5), angles)
def test_rpy_round_trip(r, p, y):
    R = rpy_to_R(np.array([r, p, y]))
    np.testing.assert_allclose(rpy_to_R(R_to_rpy(R)), R, atol=1e-9)


def test_rpy_at_gimbal_lock():
    for R in (np.array([[0.0, -1, 0], [0, 0, 1], [-1, 0, 0]]), rpy_to_R(np.array([0.4, -np.pi / 2, 0.1]))):
        np.testing.assert_allclose(rpy_to_R(R_to_rpy(R)), R, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(0.0, np.pi - 1e-3))
def test_exp_log_and_quaternion_round_trip(axis, angle):
    a = np.array(axis)
    if np.linalg.norm(a) < 1e-3:
        return
    w = a / np.linalg.norm(a) * angle
    R = so3_exp(w)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(so3_log(R), w, atol=1e-6)
    q = R_to_quat_xyzw(R)
    np.testing.assert_allclose(quat_xyzw_to_R(q), R, atol=1e-9)
    np.testing.assert_allclose(wxyz_to_xyzw(xyzw_to_wxyz(q)), q)
    assert xyzw_to_wxyz(q)[0] == q[3]


def test_log_near_pi():
    w = np.array([0.0, 1.0, 0.0]) * (np.pi - 1e-8)
    np.testing.assert_allclose(np.abs(so3_log(so3_exp(w))), np.abs(w), atol=1e-4)


def test_inverse_transform():
    T = make_T(rpy_to_R(np.array([0.1, 0.2, 0.3])), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(T @ inv_T(T), np.eye(4), atol=1e-12)


def test_look_at_is_optical_frame():
    R = look_at_R(np.array([0.0, -1.0, 0.0]), np.zeros(3), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(R[:, 2], [0, 1, 0], atol=1e-12)  # looks forward
    np.testing.assert_allclose(R[:, 0], [1, 0, 0], atol=1e-12)  # x right
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)  # y down
