"""Soft shadows of the lamps: one exponential shadow map per lamp.

From the lamp's centre, rays over a square grid of directions find the nearest surface (every
shape, the receivers too; the shapes that keep still are cast once per look, `ShadowCaster`, and
the moving ones on the texels they cover); the map stores exp(c · (distance - far)), blurred by
the penumbra a lamp of its radius casts, and a point at distance d from the lamp is lit by the
fraction exp(c · (far - d)) · map (at most 1). Filtering the exponentials gives soft shadow edges
for one lookup per point: at an edge the map averages the receiver's own depth (lit) with the
occluder's; a point next to its occluder is lit rather than acne-speckled.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.sim.raycast.geometry import Shape, cast
from houston.sim.raycast.shading import PointLight

__all__ = [
    "BORDER_FADE",
    "ESM_SHARPNESS_PER_M",
    "TYPICAL_GAP_M",
    "ShadowCaster",
    "ShadowMap",
    "ShadowMapSpec",
]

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


class ShadowCaster:
    """One lamp's grid of shadow-map directions over `spec`, with the nearest distance to the
    shapes that do not move (`static`: the table, clutter) cast once; `map` adds the shapes of
    one state (tools, needle), cast only on the texels their bounding spheres cover."""

    def __init__(self, light: PointLight, static: tuple[Shape, ...], spec: ShadowMapSpec) -> None:
        self.light = light
        self.origin = np.asarray(light.position_m, dtype=float)
        to_target = np.asarray(spec.center, dtype=float) - self.origin
        self.dist_m = float(np.linalg.norm(to_target))
        self.forward = to_target / self.dist_m
        helper = np.array([0.0, 0.0, 1.0]) if abs(self.forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        self.right = np.cross(self.forward, helper)
        self.right /= np.linalg.norm(self.right)
        self.up = np.cross(self.right, self.forward)
        half_angle = min(np.arcsin(min(spec.radius_m / self.dist_m, 1.0)), _MAX_HALF_ANGLE_RAD)
        self.tan_half = float(np.tan(half_angle))
        self.size = spec.size_px
        s = (np.arange(self.size) + 0.5) / self.size * 2 - 1
        x, y = np.meshgrid(s, s)
        dirs = (
            self.forward[None] + (x.reshape(-1, 1) * self.right + y.reshape(-1, 1) * self.up) * self.tan_half
        )
        self.dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
        self.far_m = self.dist_m + spec.radius_m
        t, _ = cast(static, self.origin, self.dirs)
        self.static_depth = np.minimum(t, self.far_m)
        texel_m = 2 * self.tan_half * self.dist_m / self.size
        penumbra_px = light.radius_m * TYPICAL_GAP_M / max(self.dist_m - TYPICAL_GAP_M, 1e-3) / texel_m
        # Sigma (px) of the blur a lamp of this radius casts (none: a point, sharp shadows).
        self.blur_sigma_px = penumbra_px / 2 if penumbra_px > 0.5 else None
        moments = self._moment(self.static_depth).reshape(self.size, self.size)
        if self.blur_sigma_px is not None:
            moments = cv2.GaussianBlur(moments, (0, 0), self.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
        self.static_moments = moments

    def texels(self, shapes: tuple[Shape, ...]) -> np.ndarray:
        """Indices of the texels whose rays may meet `shapes`: the union of the squares that
        bound each shape's bounding sphere in the map (every texel where one reaches behind the lamp)."""
        covered = np.zeros((self.size, self.size), bool)
        for shape in shapes:
            v = shape.bound_center - self.origin
            x, y, z = float(v @ self.right), float(v @ self.up), float(v @ self.forward)
            r = shape.bound_radius
            if z - r <= 1e-6:
                return np.arange(self.size * self.size)
            corners_x = [(x + dx) / (z + dz) for dx in (-r, r) for dz in (-r, r)]
            corners_y = [(y + dy) / (z + dz) for dy in (-r, r) for dz in (-r, r)]
            u0, u1 = self._texel(min(corners_x)) - 1, self._texel(max(corners_x)) + 2
            v0, v1 = self._texel(min(corners_y)) - 1, self._texel(max(corners_y)) + 2
            if u1 <= 0 or v1 <= 0 or u0 >= self.size or v0 >= self.size:
                continue
            covered[max(v0, 0) : v1, max(u0, 0) : u1] = True
        return np.flatnonzero(covered)

    def _texel(self, tangent: float) -> int:
        """The texel column (or row) at or below a tangent of the view angle."""
        return int(np.floor((tangent / self.tan_half + 1) / 2 * self.size - 0.5))

    def map(self, moving: tuple[Shape, ...]) -> ShadowMap:
        """The shadow map of the static shapes and `moving` together. The blur is linear, so only
        the texels the moving shapes come nearer at are blurred anew, over the box they span
        (widened by the kernel's reach) and added to the static shapes' blurred map."""
        texels = self.texels(moving) if moving else np.zeros(0, np.int64)
        if not texels.size:
            return ShadowMap(self, self.static_moments)
        t, _ = cast(moving, self.origin, self.dirs[texels])
        closer = t < self.static_depth[texels]
        if not closer.any():
            return ShadowMap(self, self.static_moments)
        rows, cols = np.divmod(texels[closer], self.size)
        reach = 0 if self.blur_sigma_px is None else int(np.ceil(4 * self.blur_sigma_px)) + 2
        r0, r1 = max(rows.min() - reach, 0), min(rows.max() + reach + 1, self.size)
        c0, c1 = max(cols.min() - reach, 0), min(cols.max() + reach + 1, self.size)
        delta = np.zeros((r1 - r0, c1 - c0))
        delta[rows - r0, cols - c0] = self._moment(t[closer]) - self._moment(
            self.static_depth[texels[closer]]
        )
        if self.blur_sigma_px is not None:
            delta = cv2.GaussianBlur(delta, (0, 0), self.blur_sigma_px, borderType=cv2.BORDER_REPLICATE)
        moments = self.static_moments.copy()
        moments[r0:r1, c0:c1] += delta
        # Texels a bilinear sample at (row, col) reads that changed: those at (row..row+1, col..col+1).
        moved = np.zeros((self.size, self.size), np.uint8)
        moved[r0:r1, c0:c1] = delta != 0
        read = cv2.dilate(
            moved, np.ones((2, 2), np.uint8), anchor=(0, 0), borderType=cv2.BORDER_CONSTANT, borderValue=0
        )
        return ShadowMap(self, moments, read.astype(bool))

    def coords(self, points: np.ndarray) -> np.ndarray:
        """Where world points (N, 3) fall in this lamp's map (4, N) float32: texel column and row
        (-1 for a point outside the map, which is lit), the exponential test's log gain, and the
        fade of shadows toward the map's border."""
        v = np.asarray(points, dtype=float) - self.origin
        dist = np.linalg.norm(v, axis=1)
        ahead = np.maximum(v @ self.forward, 1e-9)
        px = ((v @ self.right) / ahead / self.tan_half + 1) / 2 * self.size - 0.5
        py = ((v @ self.up) / ahead / self.tan_half + 1) / 2 * self.size - 0.5
        inside = (
            (px >= 0) & (px <= self.size - 1) & (py >= 0) & (py <= self.size - 1) & (v @ self.forward > 0)
        )
        from_border = np.minimum(np.minimum(px, self.size - 1 - px), np.minimum(py, self.size - 1 - py))
        out = np.empty((4, len(v)), np.float32)
        out[0] = np.where(inside, px, -1.0)
        out[1] = np.where(inside, py, -1.0)
        out[2] = ESM_SHARPNESS_PER_M * (self.far_m - dist)
        out[3] = np.clip(from_border / (BORDER_FADE * self.size), 0, 1)
        return out

    def _moment(self, depth_m: np.ndarray) -> np.ndarray:
        return np.exp(ESM_SHARPNESS_PER_M * (np.minimum(depth_m, self.far_m) - self.far_m))


class ShadowMap:
    """The exponential shadow map of a `ShadowCaster`'s lamp: its blurred moments (size, size),
    and (size, size) bool where a bilinear sample there reads moments that differ from the still
    shapes' own map (none: nowhere)."""

    def __init__(self, caster: ShadowCaster, moments: np.ndarray, changed: np.ndarray | None = None) -> None:
        self.caster = caster
        self.moments = moments
        self.changed = changed

    def visibility(self, points: np.ndarray) -> np.ndarray:
        """Lit fraction (N,) in 0..1 of world points (N, 3); points outside the map are lit, and
        shadows fade out toward its border."""
        return self.sample(self.caster.coords(points))

    def sample(self, coords: np.ndarray) -> np.ndarray:
        """Lit fraction (N,) at `ShadowCaster.coords` (4, N)."""
        x, y, log_gain, fade = (np.asarray(c, float) for c in coords)
        out = np.ones(len(x))
        inside = np.flatnonzero(x >= 0)
        if not inside.size:
            return out
        x, y, log_gain, fade = x[inside], y[inside], log_gain[inside], fade[inside]
        size = self.caster.size
        x0 = np.minimum(np.floor(x).astype(int), size - 2)
        y0 = np.minimum(np.floor(y).astype(int), size - 2)
        fx, fy = x - x0, y - y0
        m = self.moments
        sample = (
            m[y0, x0] * (1 - fx) * (1 - fy)
            + m[y0, x0 + 1] * fx * (1 - fy)
            + m[y0 + 1, x0] * (1 - fx) * fy
            + m[y0 + 1, x0 + 1] * fx * fy
        )
        out[inside] = 1 - fade * (1 - np.clip(np.exp(np.minimum(log_gain, _MAX_EXPONENT)) * sample, 0, 1))
        return out

    def changed_at(self, coords: np.ndarray) -> np.ndarray:
        """(N,) bool: which of `ShadowCaster.coords` (4, N) sample moments the still shapes' own
        map does not have."""
        out = np.zeros(coords.shape[1], bool)
        if self.changed is None:
            return out
        inside = coords[0] >= 0
        size = self.caster.size
        x0 = np.minimum(np.floor(coords[0, inside]).astype(int), size - 2)
        y0 = np.minimum(np.floor(coords[1, inside]).astype(int), size - 2)
        out[inside] = self.changed[y0, x0]
        return out
