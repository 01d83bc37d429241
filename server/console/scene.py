"""What the console draws in the 3D view, as pure functions of what the controller saw: the
needle cloud (inliers green, outliers red), the fitted circle, its normal and tip, and the
poses of arms and cameras in viser's (wxyz, position) form."""

from __future__ import annotations

import numpy as np

from houston.control.needle_observer import needle_frame
from houston.core.needle_state import NeedleState
from houston.core.transforms import R_to_quat_xyzw, xyzw_to_wxyz

INLIER_RGB = np.array([40, 200, 80], np.uint8)
OUTLIER_RGB = np.array([230, 60, 50], np.uint8)


def viser_pose(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(wxyz (4,), position (3,)) of a transform (4, 4)."""
    return xyzw_to_wxyz(R_to_quat_xyzw(T[:3, :3])), np.asarray(T[:3, 3], float)


def cloud_colors(state: NeedleState) -> tuple[np.ndarray, np.ndarray]:
    """Points (N, 3) float32 and colours (N, 3) uint8 of an estimate's cloud."""
    points = np.asarray(state.cloud, np.float32).reshape(-1, 3)
    mask = np.asarray(state.inlier_mask, bool)
    if mask.shape != (len(points),):
        mask = np.zeros(len(points), bool)
    return points, np.where(mask[:, None], INLIER_RGB, OUTLIER_RGB).astype(np.uint8)


def circle_points(state: NeedleState, radius_m: float, n: int = 64) -> np.ndarray:
    """Points (n + 1, 3) around the fitted circle, closed (empty if no circle was found)."""
    if not state.found or state.center is None or state.normal is None:
        return np.zeros((0, 3))
    z = state.normal / np.linalg.norm(state.normal)
    x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    return state.center + radius_m * (np.outer(np.cos(t), x) + np.outer(np.sin(t), y))


def circle_segments(points: np.ndarray) -> np.ndarray:
    """Line segments (n, 2, 3) joining consecutive points."""
    return np.stack([points[:-1], points[1:]], axis=1) if len(points) > 1 else np.zeros((0, 2, 3))


def normal_segment(state: NeedleState, length_m: float = 0.01) -> np.ndarray:
    """(1, 2, 3): the circle's centre to a point along its normal (empty without a circle)."""
    if not state.found or state.center is None or state.normal is None:
        return np.zeros((0, 2, 3))
    return np.array([[state.center, state.center + length_m * state.normal / np.linalg.norm(state.normal)]])


def needle_pose(state: NeedleState) -> np.ndarray | None:
    """T_world_needle of a found estimate with a tip, else None."""
    return needle_frame(state) if state.found and state.tip is not None else None
