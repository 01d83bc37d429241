"""The still layer: what the shapes that keep still while a trial runs (the table and its drape,
clutter, the surroundings behind them) send toward one camera in one look, drawn once, tile by
tile as windows ask for them.

Each pixel keeps the light its surface sends the eye from the surroundings and, apart, from each
lamp unshadowed; a frame then looks up each lamp's shadow at the pixel's point (the moving tools'
shadows change from frame to frame) and adds them up. Shading is linear in each lamp's
visibility, so this is the frame's own shading; only at the still shapes' silhouettes is the
shadow of a supersampled pixel looked up at one point (the mean of its samples' hits).
"""

from __future__ import annotations

import zlib
from collections import OrderedDict
from dataclasses import dataclass, fields

import numpy as np

from houston.sim.pinhole import CameraModel
from houston.sim.raycast.geometry import cast
from houston.sim.raycast.pixels import MaterialArrays, pixel_rays, surface_points
from houston.sim.raycast.scene import Part, RaycastScene
from houston.sim.raycast.shading import Environment, PointLight, environment_radiance, shade_parts
from houston.sim.raycast.shadows import ShadowCaster, ShadowMap

__all__ = [
    "STILL_PARTS",
    "TILE_PX",
    "WINDOWS_KEPT",
    "StillLayer",
    "StillPixels",
    "id_edges",
    "supersample_offsets",
]

STILL_PARTS = (Part.TABLE, Part.CLUTTER)  # the shapes that keep still while a trial runs
TILE_PX = 32  # side (px) of the square tiles the layer is drawn in
WINDOWS_KEPT = 8  # windows kept assembled
_DARK = Environment((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
_TILE_SEED_OFFSET = 1 << 20  # tile indices may be negative (a window's margin); seeds may not


@dataclass(frozen=True)
class StillPixels:
    """The still shapes through N pixels: the ray's distance t (N,) (m, inf where none is hit),
    the scene's shape index (N,) (-1: none), the surface point (N, 3) (m, world), the light it
    sends the eye from the surroundings (N, 3) and from each of L lamps, unshadowed (N, L, 3),
    where the point falls in each lamp's shadow map (N, L, 4) (`ShadowCaster.coords`) and how
    lit it is there by the still shapes alone (N, L)."""

    t: np.ndarray
    index: np.ndarray
    points: np.ndarray
    ambient: np.ndarray
    lamps: np.ndarray
    shadow: np.ndarray
    still_lit: np.ndarray

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The fields in order (not copied)."""
        return tuple(getattr(self, f.name) for f in fields(self))

    def lit(self, maps: tuple[ShadowMap, ...], rows: np.ndarray) -> np.ndarray:
        """Radiance (M, 3) of pixels `rows` (M,) under the lamps' shadow maps of this frame: only
        where a map changed (the moving shapes' shadows) is it sampled again."""
        out = self.ambient[rows].copy()
        for j, shadow_map in enumerate(maps):
            visibility = self.still_lit[rows, j]
            coords = self.shadow[rows, j].T
            again = np.flatnonzero(shadow_map.changed_at(coords))
            if again.size:
                visibility[again] = shadow_map.sample(coords[:, again])
            out += self.lamps[rows, j] * visibility[:, None]
        return out


def supersample_offsets(s: int, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (count, s*s) in u and in v (px) of s x s stratified, jittered samples per pixel."""
    grid = (np.arange(s) + 0.5) / s - 0.5
    ou, ov = (g.ravel() for g in np.meshgrid(grid, grid))
    jitter = rng.uniform(-0.5 / s, 0.5 / s, (count, s * s, 2))
    return ou + jitter[..., 0], ov + jitter[..., 1]


def id_edges(ids: np.ndarray, counts: np.ndarray | None = None) -> np.ndarray:
    """(H, W) bool: pixels with a 4-neighbour of another shape id in `ids` (H, W); with `counts`
    (H, W) bool, only pairs where one of the two pixels counts."""
    edge = np.zeros(ids.shape, bool)
    across = ids[:, 1:] != ids[:, :-1]
    down = ids[1:, :] != ids[:-1, :]
    if counts is not None:
        across &= counts[:, 1:] | counts[:, :-1]
        down &= counts[1:, :] | counts[:-1, :]
    edge[:, 1:] |= across
    edge[:, :-1] |= across
    edge[1:, :] |= down
    edge[:-1, :] |= down
    return edge


class StillLayer:
    """The still shapes of `scene` through camera `model`, lit by `lamps` (each apart; `casters`
    their shadow casters over the still shapes) and `environment`; silhouettes supersampled
    `supersampling`² times, jittered from `seed`."""

    def __init__(
        self,
        scene: RaycastScene,
        materials: MaterialArrays,
        lamps: tuple[PointLight, ...],
        casters: tuple[ShadowCaster, ...],
        environment: Environment,
        model: CameraModel,
        supersampling: int,
        seed: int,
    ) -> None:
        still = [i for i, part in enumerate(scene.parts) if part in STILL_PARTS]
        self._scene, self._materials = scene, materials
        self._shapes = tuple(scene.shapes[i] for i in still)
        self._index = np.asarray(still, np.int64)
        self._lamps, self._environment = lamps, environment
        self._still_maps = tuple(ShadowMap(c, c.static_moments) for c in casters)
        self._model = model
        self._origin = model.T_world_camera[:3, 3].astype(float)
        self._supersampling = supersampling
        self._seed = [seed, zlib.crc32(model.name.encode())]
        self._tiles: dict[tuple[int, int], StillPixels] = {}
        self._windows: OrderedDict[tuple[int, int, int, int], StillPixels] = OrderedDict()

    def pixels(self, u0: int, v0: int, w: int, h: int) -> StillPixels:
        """The layer over pixels u0 .. u0 + w - 1, v0 .. v0 + h - 1 (row-major, N = w * h); the
        last few windows asked for are kept (a controller often looks at the same one again)."""
        key = (u0, v0, w, h)
        if key in self._windows:
            self._windows.move_to_end(key)
            return self._windows[key]
        found = self._assemble(u0, v0, w, h)
        self._windows[key] = found
        if len(self._windows) > WINDOWS_KEPT:
            self._windows.popitem(last=False)
        return found

    def _assemble(self, u0: int, v0: int, w: int, h: int) -> StillPixels:
        n = TILE_PX
        keys = [
            (tu, tv)
            for tv in range(v0 // n, (v0 + h - 1) // n + 1)
            for tu in range(u0 // n, (u0 + w - 1) // n + 1)
        ]
        missing = [k for k in keys if k not in self._tiles]
        if missing:
            self._tiles.update(zip(missing, self._draw_tiles(missing), strict=True))
        out: list[np.ndarray] = []
        for tu, tv in keys:
            tile = self._tiles[(tu, tv)].arrays()
            if not out:
                out = [np.empty((h, w, *a.shape[1:]), a.dtype) for a in tile]
            a0, a1 = max(tv * n, v0), min((tv + 1) * n, v0 + h)
            b0, b1 = max(tu * n, u0), min((tu + 1) * n, u0 + w)
            src = (slice(a0 - tv * n, a1 - tv * n), slice(b0 - tu * n, b1 - tu * n))
            dst = (slice(a0 - v0, a1 - v0), slice(b0 - u0, b1 - u0))
            for whole, part in zip(out, tile, strict=True):
                whole[dst] = part.reshape(n, n, *part.shape[1:])[src]
        return StillPixels(*(a.reshape(h * w, *a.shape[2:]) for a in out))

    def _cast(self, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t, local = cast(self._shapes, self._origin, dirs, self._model.near_m)
        index = np.full(len(t), -1, np.int64)
        index[local >= 0] = self._index[local[local >= 0]]
        return t, index

    @staticmethod
    def _tile_seed(key: tuple[int, int]) -> tuple[int, int]:
        return key[0] + _TILE_SEED_OFFSET, key[1] + _TILE_SEED_OFFSET

    def _draw_tiles(self, keys: list[tuple[int, int]]) -> list[StillPixels]:
        """Tiles `keys` (tu, tv), drawn together; each cast with a one-pixel apron so that
        silhouettes on its border are found."""
        n = TILE_PX + 2
        grid_v, grid_u = np.mgrid[-1 : n - 1, -1 : n - 1]
        uu = np.concatenate([(grid_u + tu * TILE_PX).ravel() for tu, _ in keys]).astype(float)
        vv = np.concatenate([(grid_v + tv * TILE_PX).ravel() for _, tv in keys]).astype(float)
        dirs, _ = pixel_rays(self._model, uu, vv)
        t, index = self._cast(dirs)
        edge = np.concatenate([id_edges(ids)[1:-1, 1:-1].ravel() for ids in index.reshape(-1, n, n)])
        inner = np.zeros((n, n), bool)
        inner[1:-1, 1:-1] = True
        keep = np.tile(inner.ravel(), len(keys))
        t, index, dirs, uu, vv = t[keep], index[keep], dirs[keep], uu[keep], vv[keep]
        hit = index >= 0
        points = np.zeros((len(t), 3), np.float32)
        points[hit] = self._origin + t[hit, None] * dirs[hit]
        ambient, lamps = self._light(dirs, t, index)
        fine = np.flatnonzero(edge)
        if fine.size:
            s = self._supersampling
            # Each tile's jitter is its own, whichever window drew it first.
            per_tile = np.bincount(fine // (TILE_PX * TILE_PX), minlength=len(keys))
            jitter = [
                supersample_offsets(
                    s, int(count), np.random.default_rng([*self._seed, *self._tile_seed(key)])
                )
                for key, count in zip(keys, per_tile, strict=True)
            ]
            ou = np.concatenate([j[0] for j in jitter])
            ov = np.concatenate([j[1] for j in jitter])
            sub_u, sub_v = (uu[fine, None] + ou).ravel(), (vv[fine, None] + ov).ravel()
            sub_dirs, _ = pixel_rays(self._model, sub_u, sub_v)
            sub_t, sub_index = self._cast(sub_dirs)
            sub_ambient, sub_lamps = self._light(sub_dirs, sub_t, sub_index)
            ambient[fine] = sub_ambient.reshape(fine.size, s * s, 3).mean(axis=1)
            lamps[fine] = sub_lamps.reshape(fine.size, s * s, -1, 3).mean(axis=1)
            sub_hit = sub_index >= 0
            sub_points = self._origin + np.where(sub_hit, sub_t, 0.0)[:, None] * sub_dirs
            weight = sub_hit.reshape(fine.size, s * s, 1)
            counts = weight.sum(axis=1)
            any_hit = counts[:, 0] > 0
            sums = (sub_points.reshape(fine.size, s * s, 3) * weight).sum(axis=1)
            points[fine[any_hit]] = sums[any_hit] / counts[any_hit]
        shadow = np.zeros((len(t), len(self._still_maps), 4), np.float32)
        still_lit = np.ones((len(t), len(self._still_maps)))
        for j, still_map in enumerate(self._still_maps):
            coords = still_map.caster.coords(points)
            shadow[:, j] = coords.T
            still_lit[:, j] = still_map.sample(coords)
        drawn = StillPixels(t, index, points, ambient, lamps, shadow, still_lit)
        size = TILE_PX * TILE_PX
        return [
            StillPixels(*(a[k * size : (k + 1) * size] for a in drawn.arrays())) for k in range(len(keys))
        ]

    def _light(self, dirs: np.ndarray, t: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Light (N, 3) from the surroundings and (N, L, 3) from each lamp, unshadowed, that the
        rays' hits (or the surroundings, where none) send back along them."""
        ambient = np.empty((len(dirs), 3), np.float32)
        lamps = np.zeros((len(dirs), len(self._lamps), 3), np.float32)
        hit = index >= 0
        ambient[~hit] = environment_radiance(self._environment, dirs[~hit].astype(np.float32))
        if hit.any():
            s = surface_points(self._scene, self._materials, self._origin, dirs[hit], t[hit], index[hit])
            diffuse, specular = shade_parts(s, (), self._environment)
            ambient[hit] = s.rgb * diffuse + specular
            for j, lamp in enumerate(self._lamps):
                diffuse, specular = shade_parts(s, (lamp,), _DARK)
                lamps[hit, j] = s.rgb * diffuse + specular
        return ambient, lamps
