"""What the console draws in the 3D view, as pure functions of what the controller saw: the
needle cloud (inliers green, outliers red), the fitted circle, its normal and tip, and the
poses of arms and cameras in viser's (wxyz, position) form."""

from __future__ import annotations

import cv2
import numpy as np

from houston.control.needle_observer import needle_frame
from houston.core.interfaces import CameraInfo, Roi
from houston.core.needle_state import NeedleState
from houston.core.tool import LND_JAW
from houston.core.transforms import R_to_quat_xyzw, inv_T, xyzw_to_wxyz

__all__ = [
    "CIRCLE_RGB",
    "CLOUD_POINT_SIZE_M",
    "CROP_ZOOM",
    "DRAPE_RGB",
    "FITTED_NEEDLE_RGB",
    "FOLLOW_DISTANCE_M",
    "FRUSTUM_RGB",
    "FRUSTUM_SCALE_M",
    "INLIER_RGB",
    "JAW_AXIS_HALF_M",
    "JAW_AXIS_RGB",
    "OUTLIER_RGB",
    "PANEL_FILL",
    "PANEL_GAP_PX",
    "PANEL_SIZE",
    "SUPERVISE_DISTANCE_M",
    "TABLE_THICKNESS_M",
    "TRUE_NEEDLE_RGB",
    "TUBE_RADIUS_M",
    "Vec3",
    "circle_points",
    "circle_segments",
    "cloud_colors",
    "follow_view",
    "initial_view",
    "label_crop",
    "needle_pose",
    "normal_segment",
    "panel_image",
    "side_by_side",
    "viser_pose",
    "waiting_panel",
    "window_pixels",
]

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


# The view's look: the drape under the arms (light grey, as on the bench), the table's thickness
# (m), the needle cloud's points (m across), the needle tubes' wire radius (m; drawn thicker than
# the 0.4 mm wire so it reads at the workspace's scale) and colours.
DRAPE_RGB = (176, 178, 184)
TABLE_THICKNESS_M = 0.01
CLOUD_POINT_SIZE_M = 0.0007
TUBE_RADIUS_M = 0.0006
FITTED_NEEDLE_RGB = (230, 180, 40)
CIRCLE_RGB = (40, 190, 230)
FRUSTUM_RGB = (150, 150, 160)
FRUSTUM_SCALE_M = 0.012
TRUE_NEEDLE_RGB = (220, 60, 60)
# Camera panels show every window at this size (width, height px), letterboxed on grey.
PANEL_SIZE = (384, 288)
PANEL_FILL = (96, 96, 100)
# The Run tab shows the cameras' panels in one row, this far apart (px).
PANEL_GAP_PX = 8
# The initial view looks at the workspace centre from the stereo camera's side, this far (m) from
# it: under viser's 75 deg field of view the presented needle's arc is some 100 px across in a
# 1400 x 900 page (74-75 px from 0.13-0.16 m), and both arms' jaws show left of the GUI panel.
SUPERVISE_DISTANCE_M = 0.10


Vec3 = tuple[float, float, float]


def _vec3(v: np.ndarray) -> Vec3:
    return float(v[0]), float(v[1]), float(v[2])


def initial_view(T_world_camera: np.ndarray, look_at: np.ndarray) -> tuple[Vec3, Vec3, Vec3]:
    """(position, look_at, up) of a view from the stereo camera's side: on the line from
    `look_at` (3,) through the camera, `SUPERVISE_DISTANCE_M` from `look_at`, z up (world, m)."""
    camera = np.asarray(T_world_camera[:3, 3], float)
    target = np.asarray(look_at, float)
    away = camera - target
    position = target + SUPERVISE_DISTANCE_M * away / np.linalg.norm(away)
    return _vec3(position), _vec3(target), (0.0, 0.0, 1.0)


def panel_image(rgb: np.ndarray, size: tuple[int, int] = PANEL_SIZE) -> np.ndarray:
    """An (H, W, 3) window scaled (keeping its aspect) into a `size` panel on grey, so small
    windows show their wire and every panel has the same size."""
    width, height = size
    h, w = rgb.shape[:2]
    scale = min(width / w, height / h)
    new_w, new_h = max(1, round(w * scale)), max(1, round(h * scale))
    interpolation = cv2.INTER_NEAREST if scale >= 2 else cv2.INTER_AREA
    scaled = cv2.resize(np.ascontiguousarray(rgb), (new_w, new_h), interpolation=interpolation)
    out = np.empty((height, width, 3), np.uint8)
    out[:] = PANEL_FILL
    u0, v0 = (width - new_w) // 2, (height - new_h) // 2
    out[v0 : v0 + new_h, u0 : u0 + new_w] = scaled
    return out


def side_by_side(panels: list[np.ndarray]) -> np.ndarray:
    """Panels of one height (H, W_i, 3) in a row, a strip of the panel fill between them."""
    gap = np.empty((panels[0].shape[0], PANEL_GAP_PX, 3), np.uint8)
    gap[:] = PANEL_FILL
    row = [panels[0]]
    for panel in panels[1:]:
        row += [gap, panel]
    return np.concatenate(row, axis=1)


def waiting_panel(text: str, size: tuple[int, int] = PANEL_SIZE) -> np.ndarray:
    """A grey panel saying what it waits for (never a black square)."""
    width, height = size
    out = np.empty((height, width, 3), np.uint8)
    out[:] = PANEL_FILL
    cv2.putText(out, text, (12, height // 2), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (235, 235, 235), 1, cv2.LINE_AA)
    return out


# The follow view keeps this distance (m) from the needle.
FOLLOW_DISTANCE_M = 0.08


def follow_view(
    position: np.ndarray, look_at: np.ndarray, needle_center: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(position, look_at) of a view that keeps the needle centred, FOLLOW_DISTANCE_M away, from
    the direction the view (position (3,), look_at (3,)) looks from now."""
    away = np.asarray(position, float) - np.asarray(look_at, float)
    norm = np.linalg.norm(away)
    direction = away / norm if norm > 1e-9 else np.array([0.0, -1.0, 1.0]) / np.sqrt(2)
    center = np.asarray(needle_center, float)
    return center + FOLLOW_DISTANCE_M * direction, center


# Label crops are shown this many times their size, pixel for pixel, with the jaws' axis drawn
# this long (m) each side of the jaws' middle.
CROP_ZOOM = 3
JAW_AXIS_HALF_M = 0.004
JAW_AXIS_RGB = (250, 160, 30)


def window_pixels(
    points_world: np.ndarray, info: CameraInfo, T_world_camera: np.ndarray, roi: Roi
) -> np.ndarray | None:
    """Pixels (N, 2) in window `roi` of a camera of world points (N, 3), m; None if any of them
    lies behind the camera."""
    p = (inv_T(T_world_camera) @ np.column_stack([points_world, np.ones(len(points_world))]).T)[:3]
    if np.any(p[2] <= 0):
        return None
    return info.window(roi).project(p.T)


def label_crop(
    rgb: np.ndarray, roi: Roi, info: CameraInfo, T_world_camera: np.ndarray, T_world_tool: np.ndarray
) -> np.ndarray:
    """A grasp-policy crop (H, W, 3) as the Label tab shows it: `CROP_ZOOM` times larger by
    nearest neighbour (each camera pixel a block), the jaws' axis (the tool's x through the middle
    of its jaws, `T_world_tool` the encoders' tool pose) drawn over it with a dot at the middle."""
    out = cv2.resize(
        np.ascontiguousarray(rgb), None, fx=CROP_ZOOM, fy=CROP_ZOOM, interpolation=cv2.INTER_NEAREST
    )
    middle = LND_JAW.grip_point(T_world_tool)
    ends = middle + np.outer([-JAW_AXIS_HALF_M, 0.0, JAW_AXIS_HALF_M], T_world_tool[:3, 0])
    uv = window_pixels(ends, info, T_world_camera, roi)
    if uv is None:
        return out
    # Pixel centres: camera pixel (u, v) covers zoomed pixels CROP_ZOOM * u .. CROP_ZOOM * u + 2.
    px = np.round((uv + 0.5) * CROP_ZOOM - 0.5).astype(np.int32)
    cv2.line(out, tuple(px[0]), tuple(px[2]), JAW_AXIS_RGB, 1, cv2.LINE_AA)
    cv2.circle(out, tuple(px[1]), CROP_ZOOM + 1, JAW_AXIS_RGB, 1, cv2.LINE_AA)
    return out
