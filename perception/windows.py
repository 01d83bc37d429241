"""Windows (regions of interest) of rectified stereo cameras and their calibrations."""

from __future__ import annotations

import numpy as np

from houston.control.interfaces import CameraInfo, Roi
from houston.perception.triangulate import stereo_baseline_m


def window_info(info: CameraInfo, roi: Roi) -> CameraInfo:
    """Calibration of a window of a camera: the principal point shifted by its corner."""
    K, P = info.K.copy(), info.P.copy()
    K[0, 2] -= roi.u0
    K[1, 2] -= roi.v0
    P[0, 2] -= roi.u0
    P[1, 2] -= roi.v0
    return CameraInfo(roi.width, roi.height, K, P, info.frame_id, info.D, info.R, info.distortion_model)


def stereo_windows(
    left: CameraInfo,
    right: CameraInfo,
    point_left: np.ndarray,
    width: int,
    height: int,
    offset_px: np.ndarray | None = None,
) -> tuple[Roi, Roi]:
    """Left and right windows on the same rows, both showing `point_left` (3,), a point in the
    left optical frame (m), shifted by `offset_px` (2,); clipped to the images."""
    width, height = min(width, left.width), min(height, left.height)
    x, y, z = point_left
    u = left.P[0, 0] * x / z + left.P[0, 2]
    v = left.P[1, 1] * y / z + left.P[1, 2]
    du, dv = (0.0, 0.0) if offset_px is None else offset_px
    u0 = int(np.clip(round(u - width / 2 + du), 0, left.width - width))
    v0 = int(np.clip(round(v - height / 2 + dv), 0, left.height - height))
    disparity = left.P[0, 0] * stereo_baseline_m(left, right) / z + right.P[0, 2] - left.P[0, 2]
    u0_r = int(np.clip(round(u0 - disparity), 0, right.width - width))
    return Roi(u0, v0, width, height), Roi(u0_r, v0, width, height)
