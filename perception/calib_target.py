"""Where a camera, or a rectified stereo pair, sees the calibration target's corners
(`core.calibration_target`)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.calibration_target import CharucoTarget
from houston.core.interfaces import CameraInfo
from houston.perception.triangulate import triangulate

__all__ = ["TargetView", "detect_target", "stereo_target_points"]


@dataclass(frozen=True)
class TargetView:
    """Where a view found the target's corners: their ids (M,) and pixels (M, 2), or (for a
    stereo pair) their points in the left optical frame (M, 3), m."""

    corner_ids: np.ndarray
    points: np.ndarray


def detect_target(target: CharucoTarget, image: np.ndarray) -> TargetView:
    """The corners one image (H, W, 3) RGB or (H, W) grey shows: ids (M,) and sub-pixel
    pixels (M, 2); none found: empty arrays."""
    grey = image if image.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
    corners, ids, _, _ = cv2.aruco.CharucoDetector(target.board).detectBoard(grey)
    if ids is None or corners is None:
        return TargetView(np.zeros(0, np.int64), np.zeros((0, 2)))
    return TargetView(ids.ravel().astype(np.int64), corners.reshape(-1, 2).astype(float))


def stereo_target_points(
    target: CharucoTarget, left: np.ndarray, right: np.ndarray, left_info: CameraInfo, right_info: CameraInfo
) -> TargetView:
    """The corners both images of a rectified pair show, triangulated: ids (M,) and points
    (M, 3) in the left optical frame, m; a corner whose rows differ by more than a pixel in
    the two images (a false match) is left out."""
    a, b = detect_target(target, left), detect_target(target, right)
    common, ia, ib = np.intersect1d(a.corner_ids, b.corner_ids, return_indices=True)
    uv_left, uv_right = a.points[ia], b.points[ib]
    same_row = np.abs(uv_left[:, 1] - uv_right[:, 1]) <= 1.0
    points = triangulate(uv_left[same_row], uv_right[same_row], left_info, right_info)
    return TargetView(common[same_row], points)
