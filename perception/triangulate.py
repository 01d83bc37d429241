"""Stereo triangulation of row peaks on a rectified pair (left optical frame, metres)."""

from __future__ import annotations

import numpy as np

from houston.core.interfaces import CameraInfo, stereo_baseline_m

__all__ = ["match_rows", "triangulate"]


def match_rows(
    peaks_left: np.ndarray,
    peaks_right: np.ndarray,
    left: CameraInfo,
    right: CameraInfo,
    min_depth_m: float,
    max_depth_m: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Every pair of peaks on the same row whose disparity puts it between the depth bounds;
    returns matched left and right pixels, (M, 2) each."""
    if len(peaks_left) == 0 or len(peaks_right) == 0:
        return np.zeros((0, 2)), np.zeros((0, 2))
    baseline = stereo_baseline_m(left, right)
    fx = left.P[0, 0]
    same_row = peaks_left[:, None, 1] == peaks_right[None, :, 1]
    # Disparity in normalised coordinates, so windows with different principal points work.
    xl = (peaks_left[:, 0] - left.P[0, 2]) / fx
    xr = (peaks_right[:, 0] - right.P[0, 2]) / fx
    d = xl[:, None] - xr[None, :]
    ok = same_row & (d > baseline / max_depth_m) & (d < baseline / min_depth_m)
    i, j = np.nonzero(ok)
    return peaks_left[i], peaks_right[j]


def triangulate(uv_left: np.ndarray, uv_right: np.ndarray, left: CameraInfo, right: CameraInfo) -> np.ndarray:
    """3D points (M, 3) in the left optical frame of matched pixels (M, 2) on a rectified pair."""
    baseline = stereo_baseline_m(left, right)
    fx, fy, cy = left.P[0, 0], left.P[1, 1], left.P[1, 2]
    xl = (uv_left[:, 0] - left.P[0, 2]) / fx
    xr = (uv_right[:, 0] - right.P[0, 2]) / fx
    z = baseline / (xl - xr)
    return np.column_stack([xl * z, (uv_left[:, 1] - cy) / fy * z, z])
