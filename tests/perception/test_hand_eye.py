"""The hand-eye fit on synthetic poses: exact data recovered exactly, the cable error averaged
out over the poses, an outlier pose dropped and said, too few poses refused."""

import numpy as np
import pytest

from houston.core.errors import CalibrationError
from houston.core.transforms import inv_T, make_T, rot_x, rot_z, rotation_angle, so3_exp
from houston.perception.hand_eye import (
    PoseObservation,
    fit_hand_eye,
    kabsch,
)

# A 4 x 3 grid of corners 6 mm apart on the target's plane.
CORNERS = np.array([[6e-3 * i, 6e-3 * j, 0.0] for j in range(3) for i in range(4)])
T_CAMERA_BASE = make_T(rot_x(2.4) @ rot_z(0.3), np.array([0.11, 0.02, 0.29]))
T_TOOL_TARGET = make_T(rot_x(0.2), np.array([-0.009, -0.006, 0.012]))


def _poses(n: int, rng: np.random.Generator, tool_noise_m: float = 0.0, eye_noise_m: float = 0.0):
    """`n` tool poses spread over a workspace and the wrist's range, the camera's view of the
    corners through the true transforms; the encoders' tool pose off at random by `tool_noise_m`
    and the corners by `eye_noise_m` (triangulation). (The simulator's cable error is a smooth
    field over the configuration, not independent from pose to pose: issue 29's to model.)"""
    out = []
    for _ in range(n):
        true_tool = make_T(
            so3_exp(rng.uniform(-0.6, 0.6, 3)), rng.uniform([-0.05, -0.05, -0.15], [0.05, 0.05, -0.08])
        )
        seen = T_CAMERA_BASE @ true_tool @ T_TOOL_TARGET
        points = CORNERS @ seen[:3, :3].T + seen[:3, 3] + rng.normal(scale=eye_noise_m, size=CORNERS.shape)
        # The encoders' error, random from pose to pose: at the tool, tool_noise_m and 0.1 deg.
        wrong = make_T(
            so3_exp(rng.normal(scale=np.radians(0.1), size=3)), rng.normal(scale=tool_noise_m, size=3)
        )
        encoders = true_tool @ wrong if tool_noise_m else true_tool
        out.append(PoseObservation(encoders, np.arange(len(CORNERS)), points))
    return out


def _errors(T: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    d = inv_T(truth) @ T
    return float(np.linalg.norm(d[:3, 3])), float(np.degrees(rotation_angle(np.eye(3), d[:3, :3])))


def _guess(T: np.ndarray, mm: float, deg: float) -> np.ndarray:
    return (
        make_T(so3_exp(np.radians(deg) * np.array([0.6, -0.6, 0.52])), np.array([mm, -mm, mm]) * 1e-3 / 1.73)
        @ T
    )


def test_exact_poses_are_fitted_exactly_from_a_guess_5_mm_and_3_degrees_off():
    fit = fit_hand_eye(
        _poses(15, np.random.default_rng(0)),
        CORNERS,
        _guess(T_CAMERA_BASE, 5, 3),
        _guess(T_TOOL_TARGET, 3, 5),
    )
    mm, deg = _errors(fit.T_camera_base, T_CAMERA_BASE)
    assert mm < 1e-6 and deg < 1e-5
    assert fit.rms_m < 1e-8 and fit.dropped == ()


def test_random_encoder_errors_average_out_over_the_poses():
    rng = np.random.default_rng(1)
    fit = fit_hand_eye(
        _poses(20, rng, tool_noise_m=0.0005, eye_noise_m=0.0002),
        CORNERS,
        _guess(T_CAMERA_BASE, 5, 3),
        T_TOOL_TARGET,
    )
    mm, deg = _errors(fit.T_camera_base, T_CAMERA_BASE)
    assert 1e3 * mm < 1.0 and deg < 0.2, (mm, deg)  # 0.5 mm a pose and axis, 20 poses
    assert 0.0003 < fit.rms_m < 0.002  # the residuals show the error that is left


def test_an_outlier_pose_is_dropped_and_said():
    rng = np.random.default_rng(2)
    poses = _poses(12, rng, eye_noise_m=0.0001)
    bad = poses[4]
    poses[4] = PoseObservation(
        bad.T_base_tool, bad.corner_ids, bad.points_camera_m + np.array([0.01, 0.0, 0.0])
    )
    fit = fit_hand_eye(poses, CORNERS, _guess(T_CAMERA_BASE, 5, 3), T_TOOL_TARGET)
    assert fit.dropped == (4,) and 4 not in fit.kept
    assert _errors(fit.T_camera_base, T_CAMERA_BASE)[0] < 2e-4
    assert fit.pose_rms_m[4] > 0.005


def test_too_few_poses_are_refused_with_the_count():
    poses = _poses(8, np.random.default_rng(3))
    poses = [
        PoseObservation(p.T_base_tool, p.corner_ids[:2], p.points_camera_m[:2]) if i < 4 else p
        for i, p in enumerate(poses)
    ]
    with pytest.raises(CalibrationError, match="4 poses with the target seen"):
        fit_hand_eye(poses, CORNERS, T_CAMERA_BASE, T_TOOL_TARGET, min_poses=6)


def test_kabsch_recovers_a_rigid_motion():
    T = make_T(so3_exp(np.array([0.3, -1.0, 0.5])), np.array([0.1, 0.2, -0.3]))
    moved = CORNERS @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(kabsch(CORNERS, moved), T, atol=1e-12)
