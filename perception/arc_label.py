"""A needle's mask as a person labels it: the known-radius circle's arc, drawn into both images
of a rectified pair at the wire's width, then corrected by brush strokes.

`ArcLabel` is the arc in the left optical frame (centre, unit normal, a unit vector in its plane
at angle 0, the radius, the arc from `start_rad` to `end_rad` about the normal); its edits are
what an operator does to it (drag an end, move it, turn it). `Stroke` paints needle pixels or
erases them in one image. `label_masks` draws the pair's masks from both.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy.spatial import cKDTree

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.needle_state import NeedleState
from houston.core.transforms import so3_exp

__all__ = ["ARC_POINTS", "IMAGES", "ArcLabel", "Stroke", "arc_mask", "label_masks", "mask_iou"]

ARC_POINTS = 96  # points along an arc (its polyline)
ARC_DENSE_POINTS = 400  # points along an arc drawn into a mask, at least
IMAGES = ("left", "right")  # the pair's images, as strokes name them


@dataclass(frozen=True)
class ArcLabel:
    """A circular arc in the left optical frame: centre (3,) (m), unit normal (3,), unit vector
    (3,) in the circle's plane at angle 0, radius (m), the arc from `start_rad` to `end_rad`
    (counter-clockwise about the normal), and the wire's diameter (m)."""

    center_m: np.ndarray
    normal: np.ndarray
    x_axis: np.ndarray
    radius_m: float
    start_rad: float
    end_rad: float
    wire_diameter_m: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius_m) and self.radius_m > 0):
            raise HoustonError(f"arc label: the radius must be positive, got {self.radius_m}")
        if not (np.isfinite(self.wire_diameter_m) and self.wire_diameter_m > 0):
            raise HoustonError(f"arc label: the wire diameter must be positive, got {self.wire_diameter_m}")
        if not self.end_rad > self.start_rad:
            raise HoustonError("arc label: its end must come after its start")

    @staticmethod
    def from_state(state: NeedleState, radius_m: float, wire_diameter_m: float) -> ArcLabel | None:
        """The arc a found needle state spans (from its tip, angle 0, over its inliers' angles,
        the far end at the farthest inlier); None if nothing was found."""
        if not state.found or state.center is None or state.normal is None or state.tip is None:
            return None
        n = state.normal / np.linalg.norm(state.normal)
        x = state.tip - state.center
        x = x - (x @ n) * n
        if np.linalg.norm(x) == 0:
            return None
        x /= np.linalg.norm(x)
        y = np.cross(n, x)
        inliers = state.cloud[state.inlier_mask] - state.center
        if not len(inliers):
            return None
        angles = np.arctan2(inliers @ y, inliers @ x)
        start, end = min(0.0, float(angles.min())), max(0.0, float(angles.max()))
        if end - start <= 0:
            return None
        return ArcLabel(state.center.copy(), n, x, radius_m, start, end, wire_diameter_m)

    @staticmethod
    def from_pose(
        T_left_needle: np.ndarray, radius_m: float, arc_rad: float, wire_diameter_m: float
    ) -> ArcLabel:
        """The arc of a needle frame (4, 4) in the left optical frame: angle 0 its x axis (the
        tip), on to `arc_rad` about its z."""
        R, p = T_left_needle[:3, :3], T_left_needle[:3, 3]
        return ArcLabel(p.copy(), R[:, 2].copy(), R[:, 0].copy(), radius_m, 0.0, arc_rad, wire_diameter_m)

    def points(self, count: int = ARC_POINTS) -> np.ndarray:
        """`count` points (count, 3) (m, left optical frame) along the arc, start to end."""
        y = np.cross(self.normal, self.x_axis)
        angles = np.linspace(self.start_rad, self.end_rad, count)
        return self.center_m + self.radius_m * (
            np.cos(angles)[:, None] * self.x_axis + np.sin(angles)[:, None] * y
        )

    def with_ends(self, start_rad: float, end_rad: float) -> ArcLabel:
        """The arc with its ends dragged to `start_rad` and `end_rad`."""
        return replace(self, start_rad=float(start_rad), end_rad=float(end_rad))

    def moved(self, offset_m: np.ndarray) -> ArcLabel:
        """The arc moved by `offset_m` (3,) (m, left optical frame)."""
        return replace(self, center_m=self.center_m + np.asarray(offset_m, float))

    def turned(self, axis: np.ndarray, angle_rad: float) -> ArcLabel:
        """The arc turned by `angle_rad` about `axis` (3,) through its centre."""
        unit = np.asarray(axis, float) / np.linalg.norm(axis)
        R = so3_exp(unit * float(angle_rad))
        return replace(self, normal=R @ self.normal, x_axis=R @ self.x_axis)

    def to_json(self) -> dict:
        return {
            "center_m": [float(v) for v in self.center_m],
            "normal": [float(v) for v in self.normal],
            "x_axis": [float(v) for v in self.x_axis],
            "radius_m": self.radius_m,
            "start_rad": self.start_rad,
            "end_rad": self.end_rad,
            "wire_diameter_m": self.wire_diameter_m,
        }

    @staticmethod
    def from_json(data: dict) -> ArcLabel:
        return ArcLabel(
            np.asarray(data["center_m"], float),
            np.asarray(data["normal"], float),
            np.asarray(data["x_axis"], float),
            float(data["radius_m"]),
            float(data["start_rad"]),
            float(data["end_rad"]),
            float(data["wire_diameter_m"]),
        )


@dataclass(frozen=True)
class Stroke:
    """A brush stroke in one image (`IMAGES`): pixel centres (u, v) it passes, its radius (px),
    painting needle pixels or erasing them."""

    image: str
    points_px: tuple[tuple[float, float], ...]
    radius_px: float
    paint: bool

    def __post_init__(self) -> None:
        if self.image not in IMAGES:
            raise HoustonError(f"stroke: image must be one of {', '.join(IMAGES)}, got {self.image!r}")
        if not self.points_px:
            raise HoustonError("stroke: it must pass at least one point")
        if not (np.isfinite(self.radius_px) and 0 <= self.radius_px <= 50):
            raise HoustonError(f"stroke: its radius must be within 0..50 px, got {self.radius_px}")

    def apply(self, mask: np.ndarray) -> np.ndarray:
        """`mask` (H, W) bool with this stroke painted or erased."""
        brush = np.zeros(mask.shape, np.uint8)
        r = round(self.radius_px)
        for u, v in self.points_px:
            cv2.circle(brush, (round(u), round(v)), r, 1, -1)
        return (mask | brush.astype(bool)) if self.paint else (mask & ~brush.astype(bool))

    def to_json(self) -> dict:
        return {
            "image": self.image,
            "points_px": [list(p) for p in self.points_px],
            "radius_px": self.radius_px,
            "paint": self.paint,
        }

    @staticmethod
    def from_json(data: dict) -> Stroke:
        return Stroke(
            str(data["image"]),
            tuple((float(u), float(v)) for u, v in data["points_px"]),
            float(data["radius_px"]),
            bool(data["paint"]),
        )


def arc_mask(arc: ArcLabel, info: CameraInfo, shape: tuple[int, int]) -> np.ndarray:
    """(H, W) bool: the arc drawn into the image of `info` (its P maps left-frame points, the
    baseline in): the pixels whose centre lies within half the wire's width (as its nearest point
    shows it, at least 1 px in all) of the projected centreline, as a camera's pixels see a wire."""
    p = arc.points(ARC_DENSE_POINTS)
    uv = info.project_left(p)
    mask = np.zeros(shape, bool)
    if np.isnan(uv).any():
        return mask
    half = max(0.5, 0.5 * info.P[0, 0] * arc.wire_diameter_m / float(p[:, 2].min()))
    # The centreline sampled every ~1/8 px (its chord error is far below a pixel), then each pixel
    # centre near it tested against the nearest sample.
    length = float(np.sum(np.linalg.norm(np.diff(uv, axis=0), axis=1)))
    if length * 8 > len(uv):
        uv = info.project_left(arc.points(min(int(length * 8) + 2, 200_000)))
    lo = np.maximum(np.floor(uv.min(0) - half), 0).astype(int)
    hi = np.minimum(np.ceil(uv.max(0) + half), [shape[1] - 1, shape[0] - 1]).astype(int)
    if np.any(hi < lo):
        return mask
    us, vs = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    distance, _ = cKDTree(uv).query(
        np.column_stack([us.ravel(), vs.ravel()]), distance_upper_bound=half + 1e-9
    )
    near = np.isfinite(distance).reshape(us.shape)
    mask[vs[near], us[near]] = True
    return mask


def label_masks(
    arc: ArcLabel | None,
    base: tuple[np.ndarray, np.ndarray],
    strokes: tuple[Stroke, ...],
    infos: tuple[CameraInfo, CameraInfo],
) -> tuple[np.ndarray, np.ndarray]:
    """The pair's (left, right) masks (H, W) bool: the arc drawn into each (or `base`, the
    network's masks, without one), then every stroke in order."""
    masks = (
        [arc_mask(arc, info, b.shape) for info, b in zip(infos, base, strict=True)]
        if arc is not None
        else [b.copy() for b in base]
    )
    for stroke in strokes:
        k = IMAGES.index(stroke.image)
        masks[k] = stroke.apply(masks[k])
    return masks[0], masks[1]


def mask_iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two masks; 1 for two empty ones."""
    union = int((a | b).sum())
    return 1.0 if union == 0 else int((a & b).sum()) / union
