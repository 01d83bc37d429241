"""The calibration plate for the ray caster: a thin box in the jaws, its printed face (the
target's picture, margin included) at the target frame's z = 0 facing -z, the rest of it plain
white plastic."""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from houston.core.calibration_target import PLATE_THICKNESS_M, CharucoTarget
from houston.core.transforms import inv_T
from houston.sim.calib_plate import HeldPlate, plate_picture
from houston.sim.raycast.geometry import ConvexPolyhedron
from houston.sim.raycast.shading import Material

__all__ = ["PLATE_MATERIAL", "PlateTexture", "plate_shape"]

# Matte printed paper on plastic: its white, its ink (linear albedo) and roughness.
_PAPER_ALBEDO, _INK_ALBEDO = 0.3, 0.03
PLATE_MATERIAL = Material((_PAPER_ALBEDO,) * 3, 0.0, 0.85)
# The blur (texels of `calib_plate.PX_PER_SQUARE` a square) that stands in for a pixel's
# footprint: at the stereo pair's 0.2-0.3 m a square covers some 20-30 pixels, a third of these.
_FOOTPRINT_SIGMA_TEXELS = 1.2


@lru_cache(maxsize=4)
def _picture(target: CharucoTarget) -> tuple[np.ndarray, np.ndarray]:
    """The printed face's albedo (H, W) float32, blurred by a pixel's footprint, and the affine map
    (3, 3) from target points (x, y, 1) (m) to its pixels (u, v, 1)."""
    picture, to_target = plate_picture(target)
    printed = picture.astype(np.float32) / 255
    grey = np.asarray(cv2.GaussianBlur(printed, (0, 0), _FOOTPRINT_SIGMA_TEXELS), np.float32)
    albedo = _INK_ALBEDO + (_PAPER_ALBEDO - _INK_ALBEDO) * grey
    return albedo.astype(np.float32), np.linalg.inv(to_target)


def plate_shape(plate: HeldPlate, T_world_target: np.ndarray) -> ConvexPolyhedron:
    """The plate as a box (world frame, m): its printed face at the target's z = 0, the
    plate `PLATE_THICKNESS_M` thick behind it."""
    low, high = plate.outline_target_m()
    corners = np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (0.0, PLATE_THICKNESS_M)]
    )
    return ConvexPolyhedron(corners @ T_world_target[:3, :3].T + T_world_target[:3, 3])


class PlateTexture:
    """Where the held plate is now and what its faces look like."""

    def __init__(self, plate: HeldPlate, T_world_target: np.ndarray) -> None:
        self.T_target_world = inv_T(T_world_target)
        self.albedo, self.to_pixels = _picture(plate.target)

    def albedo_at(self, points: np.ndarray) -> np.ndarray:
        """Albedo (N, 3) at points (N, 3) (world, m) on the plate: the picture, bilinear, on the
        printed face; the plate's white elsewhere."""
        local = points @ self.T_target_world[:3, :3].T + self.T_target_world[:3, 3]
        uv = np.c_[local[:, :2], np.ones(len(local))] @ self.to_pixels[:2].T
        h, w = self.albedo.shape
        u = np.clip(uv[:, 0], 0, w - 1.001)
        v = np.clip(uv[:, 1], 0, h - 1.001)
        u0, v0 = u.astype(np.int64), v.astype(np.int64)
        fu, fv = (u - u0).astype(np.float32), (v - v0).astype(np.float32)
        a = self.albedo
        grey = (a[v0, u0] * (1 - fu) + a[v0, u0 + 1] * fu) * (1 - fv) + (
            a[v0 + 1, u0] * (1 - fu) + a[v0 + 1, u0 + 1] * fu
        ) * fv
        printed = local[:, 2] < PLATE_THICKNESS_M / 2
        grey = np.where(printed, grey, np.float32(_PAPER_ALBEDO))
        return np.repeat(grey[:, None], 3, axis=1).astype(np.float32)
