"""What the console draws over a camera window before it shows it: the fitted circle reprojected
(`draw_circle`) and the outline of the receiver's grasp-policy crop (`draw_crop`)."""

from __future__ import annotations

import cv2
import numpy as np

from houston.control.crops import CROPS, crop_roi, jaw_point
from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo, Roi
from houston.server.console.headless import HeadlessConsole
from houston.server.console.scene import window_pixels

__all__ = ["draw_circle", "draw_crop"]


def draw_circle(
    rgb: np.ndarray, points_world: np.ndarray, info: CameraInfo, T_world_camera: np.ndarray, roi: Roi
) -> np.ndarray:
    """The (H, W, 3) window image with the fitted circle, points (N, 3) in the world,
    reprojected into it (green polyline)."""
    out = np.ascontiguousarray(rgb).copy()
    if len(points_world) < 2:
        return out
    uv = window_pixels(points_world, info, T_world_camera, roi)
    if uv is None:
        return out
    cv2.polylines(out, [np.round(uv).astype(np.int32)], False, (40, 220, 60), 1, cv2.LINE_AA)
    return out


def draw_crop(rgb: np.ndarray, session: HeadlessConsole, camera_name: str, window: Roi) -> np.ndarray:
    """Outline, on a camera window, the grasp-policy crop of `session`'s receiver that uses it."""
    try:
        arm = session.rig.arms[session.receiver]
        for spec in CROPS.values():
            if spec.camera == camera_name:
                roi = crop_roi(session.cameras[camera_name], jaw_point(arm), spec)
                u, v = roi.u0 - window.u0, roi.v0 - window.v0
                cv2.rectangle(rgb, (u, v), (u + roi.width - 1, v + roi.height - 1), (250, 160, 30), 1)
    except HoustonError:
        pass
    return rgb
