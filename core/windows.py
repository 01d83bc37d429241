"""Windows (regions of interest) of a rectified stereo pair around a point."""

from __future__ import annotations

import numpy as np

from houston.core.interfaces import CameraInfo, Roi, stereo_baseline_m

__all__ = ["GRIPPER_WINDOW_PX", "stereo_windows"]

# The window (width, height px) around the gripper that perception segments in each image of
# the pair: the servo loops', the bench's and `houston estimate --gripper`'s.
GRIPPER_WINDOW_PX = (256, 192)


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
    z = float(point_left[2])
    u, v = left.project(point_left)[0]
    du, dv = (0.0, 0.0) if offset_px is None else offset_px
    u0 = int(np.clip(round(u - width / 2 + du), 0, left.width - width))
    v0 = int(np.clip(round(v - height / 2 + dv), 0, left.height - height))
    disparity = left.P[0, 0] * stereo_baseline_m(left, right) / z + right.P[0, 2] - left.P[0, 2]
    u0_r = int(np.clip(round(u0 - disparity), 0, right.width - width))
    return Roi(u0, v0, width, height), Roi(u0_r, v0, width, height)
