"""Soft shadows of the lamps: one exponential shadow map per lamp.

From the lamp's centre, rays over a square grid of directions find the nearest surface (every
shape, the receivers too); the map stores exp(c · (distance - far)), blurred by the penumbra a
lamp of its radius casts, and a point at distance d from the lamp is lit by the fraction
exp(c · (far - d)) · map (at most 1). Filtering the exponentials gives soft shadow edges for one
lookup per point: at an edge the map averages the receiver's own depth (lit) with the
occluder's; a point next to its occluder is lit rather than acne-speckled.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.sim.raycast.geometry import Shape, cast
from houston.sim.raycast.shading import PointLight

__all__ = ["BORDER_FADE", "ESM_SHARPNESS_PER_M", "TYPICAL_GAP_M", "ShadowMap", "ShadowMapSpec"]

# Sharpness (1/m) of the exponential test: a receiver 1 cm behind its occluder gets exp(-3).
ESM_SHARPNESS_PER_M = 300.0
# Typical gap (m) from an occluder (jaws, needle) to the drape, for the penumbra's width.
TYPICAL_GAP_M = 0.04
_MAX_HALF_ANGLE_RAD = np.deg2rad(80.0)
BORDER_FADE = 0.15  # fraction of the map's side over which shadows fade out at its border
_MAX_EXPONENT = 700.0  # exp() of float64 overflows above ~709


@dataclass(frozen=True)
class ShadowMapSpec:
    """Where a lamp's shadow map looks: at a sphere (centre (3,) m, radius m) of `size_px` texels
    a side."""

    center: np.ndarray
    radius_m: float
    size_px: int = 768


class ShadowMap:
    """The exponential shadow map of one lamp over `shapes` (all of a scene's)."""

    def __init__(self, light: PointLight, shapes: tuple[Shape, ...], spec: ShadowMapSpec) -> None:
        self.origin = np.asarray(light.position_m, dtype=float)
        to_target = np.asarray(spec.center, dtype=float) - self.origin
        dist = float(np.linalg.norm(to_target))
        self.forward = to_target / dist
        helper = np.array([0.0, 0.0, 1.0]) if abs(self.forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        self.right = np.cross(self.forward, helper)
        self.right /= np.linalg.norm(self.right)
        self.up = np.cross(self.right, self.forward)
        half_angle = min(np.arcsin(min(spec.radius_m / dist, 1.0)), _MAX_HALF_ANGLE_RAD)
        self.tan_half = float(np.tan(half_angle))
        self.size = spec.size_px
        s = (np.arange(self.size) + 0.5) / self.size * 2 - 1
        x, y = np.meshgrid(s, s)
        dirs = (
            self.forward[None] + (x.reshape(-1, 1) * self.right + y.reshape(-1, 1) * self.up) * self.tan_half
        )
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        t, _ = cast(shapes, self.origin, dirs)
        self.far_m = dist + spec.radius_m
        depth = np.minimum(t, self.far_m).reshape(self.size, self.size)
        moments = np.exp(ESM_SHARPNESS_PER_M * (depth - self.far_m))
        texel_m = 2 * self.tan_half * dist / self.size
        penumbra_px = light.radius_m * TYPICAL_GAP_M / max(dist - TYPICAL_GAP_M, 1e-3) / texel_m
        if penumbra_px > 0.5:
            moments = cv2.GaussianBlur(moments, (0, 0), penumbra_px / 2, borderType=cv2.BORDER_REPLICATE)
        self.moments = moments.astype(np.float64)

    def visibility(self, points: np.ndarray) -> np.ndarray:
        """Lit fraction (N,) in 0..1 of world points (N, 3); points outside the map are lit, and
        shadows fade out toward its border."""
        v = np.asarray(points, dtype=float) - self.origin
        dist = np.linalg.norm(v, axis=1)
        ahead = np.maximum(v @ self.forward, 1e-9)
        px = ((v @ self.right) / ahead / self.tan_half + 1) / 2 * self.size - 0.5
        py = ((v @ self.up) / ahead / self.tan_half + 1) / 2 * self.size - 0.5
        inside = (
            (px >= 0) & (px <= self.size - 1) & (py >= 0) & (py <= self.size - 1) & (v @ self.forward > 0)
        )
        out = np.ones(len(v))
        if not inside.any():
            return out
        x, y = px[inside], py[inside]
        x0 = np.minimum(np.floor(x).astype(int), self.size - 2)
        y0 = np.minimum(np.floor(y).astype(int), self.size - 2)
        fx, fy = x - x0, y - y0
        m = self.moments
        sample = (
            m[y0, x0] * (1 - fx) * (1 - fy)
            + m[y0, x0 + 1] * fx * (1 - fy)
            + m[y0 + 1, x0] * (1 - fx) * fy
            + m[y0 + 1, x0 + 1] * fx * fy
        )
        gain = np.exp(np.minimum(ESM_SHARPNESS_PER_M * (self.far_m - dist[inside]), _MAX_EXPONENT))
        from_border = np.minimum(np.minimum(x, self.size - 1 - x), np.minimum(y, self.size - 1 - y))
        fade = np.clip(from_border / (BORDER_FADE * self.size), 0, 1)
        out[inside] = 1 - fade * (1 - np.clip(gain * sample, 0, 1))
        return out
