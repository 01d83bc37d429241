"""The labelling page's canvas, as plain functions the Masks tab's callbacks call: where the pair's
two windows lie in viser's 3D scene (side by side in the plane z = 0, OpenCV-style: x right, y
down, seen from z < 0), which window pixel a click's ray or a drag's point falls on, the camera
that makes the pair fill the canvas's width, what a click or drag does (a click on the wire, a
click moved, a brush stroke) and the picture drawn of a window (the mask tinted over the image,
the fitted arc, the clicks), enlarged.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.perception.arc_label import IMAGES, ArcLabel, Stroke
from houston.perception.click_circle import PixelClick
from houston.server.datasets.mask_labels import MaskLabelSession

__all__ = [
    "BRUSH_MODES",
    "CLICK_MODES",
    "DISPLAY_SCALE",
    "FIT_MODE",
    "GRAB_PX",
    "CanvasLayout",
    "apply_gesture",
    "arc_pixels",
    "canvas_picture",
    "click_pixels",
    "point_on_canvas",
]

UNIT = 0.01  # scene units per window pixel
GAP_PX = 6.0  # window pixels between the two windows
MARGIN = 0.01  # of the canvas's width, left free at each side and at the top
DISPLAY_SCALE = 4  # each window is sent this many times larger (nearest neighbour), crisp on screen
GRAB_PX = 3.0  # a drag that starts this near (window px) a click moves that click
FIT_MODE = "click the wire"
BRUSH_MODES = ("paint", "erase")
CLICK_MODES = (FIT_MODE, *BRUSH_MODES)
MASK_RGB = np.array((255, 40, 40), np.float32)
ARC_BGR = (60, 230, 255)  # the fitted arc's centreline (RGB order in the picture: cyan)
CLICK_RGB = (255, 230, 0)


@dataclass(frozen=True)
class CanvasLayout:
    """The pair's windows (each `width_px` x `height_px`) in the scene: the left one left of
    x = 0, the right one right of it, GAP_PX apart, their tops at y = 0 down to +y."""

    width_px: int
    height_px: int

    def __post_init__(self) -> None:
        if self.width_px < 1 or self.height_px < 1:
            shape = f"{self.width_px}x{self.height_px}"
            raise HoustonError(f"canvas: windows must be at least 1x1 px, got {shape}")

    @property
    def size(self) -> tuple[float, float]:
        """A window's (width, height) in scene units."""
        return self.width_px * UNIT, self.height_px * UNIT

    def centre(self, image: str) -> tuple[float, float, float]:
        """Where window `image` (left or right) is centred in the scene."""
        w, h = self.size
        sign = -1.0 if image == IMAGES[0] else 1.0
        return (sign * (w + GAP_PX * UNIT) / 2, h / 2, 0.0)

    def pixel(self, image: str, point: np.ndarray) -> tuple[float, float]:
        """Window `image`'s pixel (u, v) (centres at integers) of a scene point in z = 0."""
        x0 = self.centre(image)[0] - self.size[0] / 2
        return float((point[0] - x0) / UNIT - 0.5), float(point[1] / UNIT - 0.5)

    def camera(self, aspect: float, fov_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, look_at, up) of a camera of vertical field of view `fov_rad` on a canvas of
        width/height `aspect` that shows the pair across the canvas's width (MARGIN at the sides
        and top), straight on."""
        if not (aspect > 0 and 0 < fov_rad < np.pi):
            raise HoustonError(f"canvas: bad camera aspect {aspect} or field of view {fov_rad}")
        w, _ = self.size
        shown_w = (2 * w + GAP_PX * UNIT) / (1 - 2 * MARGIN)
        shown_h = shown_w / aspect
        distance = shown_h / 2 / np.tan(fov_rad / 2)
        look_at = np.array([0.0, shown_h / 2 - MARGIN * shown_w, 0.0])
        return look_at + np.array([0.0, 0.0, -distance]), look_at, np.array([0.0, -1.0, 0.0])


def point_on_canvas(origin: np.ndarray, through: np.ndarray) -> np.ndarray | None:
    """Where the line from `origin` (3,) through `through` (3,) (a click's ray: its origin and
    origin + direction) meets the plane z = 0; None if it runs along it or away from it."""
    origin, through = np.asarray(origin, float), np.asarray(through, float)
    dz = through[2] - origin[2]
    if abs(dz) < 1e-12:
        return None
    s = -origin[2] / dz
    return None if s < 0 else origin + s * (through - origin)


def arc_pixels(arc: ArcLabel, info: CameraInfo) -> np.ndarray:
    """(N, 2) pixels of the arc's centreline in the image of `info` (empty if behind it)."""
    uv = info.project_left(arc.points())
    return np.zeros((0, 2)) if np.isnan(uv).any() else uv


def canvas_picture(
    rgb: np.ndarray,
    mask: np.ndarray,
    arc_uv: np.ndarray,
    clicks_uv: Sequence[tuple[float, float]],
    scale: int = DISPLAY_SCALE,
) -> np.ndarray:
    """(H·scale, W·scale, 3) uint8: the window with the mask tinted over it, the arc's centreline
    (N, 2) px and the clicks (u, v) px drawn on, enlarged `scale` times (nearest neighbour)."""
    out = rgb.astype(np.float32)
    out[mask] = 0.5 * out[mask] + 0.5 * MASK_RGB
    big = np.ascontiguousarray(np.repeat(np.repeat(out.astype(np.uint8), scale, 0), scale, 1))

    def shown(uv: np.ndarray) -> np.ndarray:  # window px (centres at integers) to the picture's, x16
        return np.round(((uv + 0.5) * scale - 0.5) * 16).astype(np.int32)

    if len(arc_uv) >= 2:
        cv2.polylines(big, [shown(np.asarray(arc_uv))], False, ARC_BGR, 1, cv2.LINE_AA, shift=4)
    for u, v in clicks_uv:
        centre = shown(np.array([u, v]))
        cv2.circle(big, (int(centre[0]), int(centre[1])), 4 * 16, CLICK_RGB, 1, cv2.LINE_AA, shift=4)
    return big


def apply_gesture(
    session: MaskLabelSession, mode: str, image: str, path_px: Sequence[tuple[float, float]], radius_px: float
) -> str:
    """Do what a click (`path_px` one pixel) or a drag (the pixels it passed, start to end) on
    window `image` means in `mode`: fitting, a click on the wire, or a drag from near a click
    (GRAB_PX) moving it to where the drag ends; painting or erasing, a brush stroke of
    `radius_px` along the path. What it did, in words."""
    if mode not in CLICK_MODES:
        raise HoustonError(f"canvas: mode must be one of {', '.join(CLICK_MODES)}, got {mode!r}")
    if not path_px:
        raise HoustonError("canvas: a gesture passes at least one pixel")
    if mode in BRUSH_MODES:
        session.stroke(Stroke(image, tuple(path_px), radius_px, mode == BRUSH_MODES[0]))
        return f"{'painted' if mode == BRUSH_MODES[0] else 'erased'} along {len(path_px)} px"
    (u0, v0), (u1, v1) = path_px[0], path_px[-1]
    grabbed = session.nearest_click(image, u0, v0, GRAB_PX) if len(path_px) > 1 else None
    if grabbed is not None:
        return session.move_click(grabbed, u1, v1)
    return session.click(image, u1, v1)


def click_pixels(clicks: Sequence[PixelClick], image: str) -> list[tuple[float, float]]:
    """The (u, v) of the clicks made in `image`."""
    return [(c.u, c.v) for c in clicks if c.image == image]
