"""The calibration target: its corners found in a rectified pair where the plate really is
(pictures warped into two cameras by the plate's true pose), a plate the cameras cannot see
giving no corners."""

import cv2
import numpy as np
import pytest

from houston.core.calibration_target import CharucoTarget
from houston.core.errors import ConfigError
from houston.core.interfaces import CameraInfo
from houston.core.transforms import make_T, rot_x, rot_y, rotation_angle
from houston.perception.calib_target import detect_target, stereo_target_points

FX, W, H, BASELINE = 700.0, 640, 480, 0.063


def _info(right: bool) -> CameraInfo:
    K = np.array([[FX, 0, W / 2], [0, FX, H / 2], [0, 0, 1.0]])
    P = np.hstack([K, [[-FX * BASELINE if right else 0.0], [0.0], [0.0]]])
    return CameraInfo(W, H, K, P, "right" if right else "left")


def _view(target: CharucoTarget, T_camera_target: np.ndarray) -> np.ndarray:
    """The plate as a camera at `T_camera_target` sees it: its picture warped by the plane's
    homography, grey background, a little blur and noise."""
    picture = target.picture()
    K = np.array([[FX, 0, W / 2], [0, FX, H / 2], [0, 0, 1.0]])
    plane = T_camera_target[:3, [0, 1, 3]]  # target (x, y, 1) -> camera point
    H_img = K @ plane @ target.picture_to_target()
    image = cv2.warpPerspective(picture, H_img, (W, H), flags=cv2.INTER_LINEAR, borderValue=90)
    image = cv2.GaussianBlur(image, (3, 3), 0.6)
    noise = np.random.default_rng(0).normal(scale=2.0, size=image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 35.0])
def test_the_pair_finds_the_corners_where_the_plate_is(tilt_deg):
    target = CharucoTarget()
    T_left_target = make_T(rot_x(np.radians(tilt_deg)) @ rot_y(np.radians(10)), np.array([0.02, 0.0, 0.22]))
    T_right_left = make_T(p=np.array([-BASELINE, 0.0, 0.0]))
    left, right = _view(target, T_left_target), _view(target, T_right_left @ T_left_target)
    seen = stereo_target_points(target, left, right, _info(False), _info(True))
    assert len(seen.corner_ids) >= 10
    truth = target.corners_target_m[seen.corner_ids] @ T_left_target[:3, :3].T + T_left_target[:3, 3]
    error_mm = 1e3 * np.linalg.norm(seen.points - truth, axis=1)
    # A 25 px square at 0.22 m: a corner to about 0.3 px, so its depth to about half a millimetre.
    assert np.median(error_mm) < 0.6 and error_mm.max() < 2.0, error_mm
    assert np.linalg.norm(np.mean(seen.points - truth, axis=0)) < 2e-4  # no bias: the frames agree


def test_a_plate_turned_away_shows_no_corners():
    target = CharucoTarget()
    T = make_T(rot_x(np.radians(95)), np.array([0.0, 0.0, 0.22]))  # seen edge-on from behind
    view = detect_target(target, _view(target, T))
    assert view.corner_ids.size == 0 and view.points.shape == (0, 2)


def test_a_target_that_cannot_be_made_is_refused():
    with pytest.raises(ConfigError, match="marker"):
        CharucoTarget(marker_m=0.009)
    with pytest.raises(ConfigError, match="dictionary"):
        CharucoTarget(dictionary="DICT_NONE")


def test_a_registration_from_the_pairs_recovers_the_arm_in_the_camera():
    """Plates drawn where an arm at 15 poses holds them, seen by the pair, fitted from a guess
    5 mm and 3 deg off (the plate's grip 3.6 mm and 5 deg off): the base comes out within a
    millimetre and a fifth of a degree (encoders exact here: the cable error is issue 29's)."""
    from houston.core.transforms import inv_T, so3_exp
    from houston.perception.hand_eye import PoseObservation, fit_hand_eye

    target = CharucoTarget()
    rng = np.random.default_rng(4)
    T_camera_base = make_T(rot_x(2.3), np.array([0.12, 0.05, 0.3]))
    T_tool_target = make_T(rot_x(0.3), np.array([0.0, -0.016, 0.01]))
    T_right_left = make_T(p=np.array([-BASELINE, 0.0, 0.0]))
    poses = []
    for _ in range(15):
        tilt = so3_exp(np.radians(rng.uniform(-25, 25, 3)))
        T_camera_target = make_T(tilt, np.array([*rng.uniform(-0.02, 0.04, 2), rng.uniform(0.18, 0.26)]))
        T_base_tool = inv_T(T_camera_base) @ T_camera_target @ inv_T(T_tool_target)
        left, right = _view(target, T_camera_target), _view(target, T_right_left @ T_camera_target)
        seen = stereo_target_points(target, left, right, _info(False), _info(True))
        poses.append(PoseObservation(T_base_tool, seen.corner_ids, seen.points))
    guess = make_T(so3_exp(np.radians(3.0) * np.array([0.6, 0.6, -0.52])), np.array([3e-3, -3e-3, 2.9e-3]))
    held = make_T(rot_x(np.radians(5.0)), np.array([0.003, 0.0, -0.002]))  # the plate as gripped, roughly
    fit = fit_hand_eye(poses, target.corners_target_m, guess @ T_camera_base, T_tool_target @ held)
    error = inv_T(T_camera_base) @ fit.T_camera_base
    assert 1e3 * np.linalg.norm(error[:3, 3]) < 1.0
    assert np.degrees(rotation_angle(np.eye(3), error[:3, :3])) < 0.2
