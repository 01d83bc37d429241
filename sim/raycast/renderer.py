"""`RaycastRenderer`: the bench drawn without pybullet, for testing perception on images it was
not trained on.

One ray per pixel centre (ROS convention: pixel (u, v) is centred at u, v) gives the z-depth and
the needle mask; pixels at silhouette edges and every pixel whose ray passes the needle's bounds
are shaded again from `supersampling`² stratified rays and averaged. Shading is Cook-Torrance
under the appearance's lamps (with exponential shadow maps) and surroundings; the camera's effects
follow. A window is rendered with a margin that its blurs reach into, on the frame's JPEG block
grid, then cropped, so a window shows what the same pixels of the whole frame show (up to noise).
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.core.transforms import inv_T
from houston.sim.pinhole import CameraModel
from houston.sim.raycast.appearance import RaycastAppearance, RaycastConfig, sample_appearance
from houston.sim.raycast.effects import JPEG_BLOCK_PX, Frame, apply_effects
from houston.sim.raycast.geometry import cast, cone_mask, normals_at
from houston.sim.raycast.scene import RaycastScene, build_scene, scene_drape
from houston.sim.raycast.shading import PointLight, SurfacePoints, environment_radiance, shade, shade_parts
from houston.sim.raycast.shadows import ShadowMap, ShadowMapSpec
from houston.sim.world import RenderResult, SimWorld

__all__ = [
    "DRAPE_LIGHTING_STEP",
    "MIN_DRAPE_WEIGHT",
    "PreparedScene",
    "RaycastRenderer",
    "RenderQuality",
    "prepare_scene",
]

_LOOKS_CACHED = 64
# The drape's lighting is shaded on every DRAPE_LIGHTING_STEP-th pixel and interpolated (its
# albedo is sampled at every pixel); a pixel with less than MIN_DRAPE_WEIGHT of drape samples
# around it is shaded on its own.
DRAPE_LIGHTING_STEP = 2
MIN_DRAPE_WEIGHT = 0.5


@dataclass(frozen=True)
class RenderQuality:
    """Cost knobs: rays per side of a supersampled pixel, texels per side of a shadow map, and the
    radius (m) around the workspace centre that the shadow maps cover."""

    supersampling: int = 3
    shadow_map_px: int = 768
    shadow_radius_m: float = 0.15

    def __post_init__(self) -> None:
        if not 1 <= self.supersampling <= 8:
            raise ConfigError(f"quality.supersampling: must be within 1..8, got {self.supersampling!r}")
        if self.shadow_map_px < 16:
            raise ConfigError(f"quality.shadow_map_px: must be >= 16, got {self.shadow_map_px!r}")
        if self.shadow_radius_m <= 0:
            raise ConfigError("quality.shadow_radius_m: must be positive")


@dataclass(frozen=True)
class PreparedScene:
    """A scene's shapes, their materials as arrays (rgb (S, 3), metallic, roughness, f0 (S,)) and
    one shadow map per lamp, shared by every camera and window of one state."""

    scene: RaycastScene
    shadow_maps: tuple[ShadowMap, ...]
    material_arrays: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def prepare_scene(scene: RaycastScene, lamps: tuple[PointLight, ...], spec: ShadowMapSpec) -> PreparedScene:
    """A scene made ready to draw: materials gathered, a shadow map per lamp cast."""
    maps = tuple(ShadowMap(lamp, scene.shapes, spec) for lamp in lamps)
    mats = scene.materials
    arrays = (
        np.asarray([m.rgb for m in mats], np.float32),
        np.asarray([m.metallic for m in mats], np.float32),
        np.asarray([m.roughness for m in mats], np.float32),
        np.asarray([m.f0 for m in mats], np.float32),
    )
    return PreparedScene(scene, maps, arrays)


_Rays = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


def _state_key(world: SimWorld, seed: int) -> tuple:
    """What a render of `world` depends on: the seed, every arm's true joints and jaw, the needle."""
    arms = tuple(
        (a.q_true.tobytes(), float(a.jaw.q[0]), a.T_world_base.tobytes()) for a in world.arms.values()
    )
    return (seed, arms, world.T_world_needle().tobytes(), world.needle, world.bench.world.table_size_m)


class RaycastRenderer:
    """Renders a `SimWorld` through any `CameraModel`, its appearance drawn from `config` by a seed;
    `name` is what reports call it."""

    name = "raycast"

    def __init__(
        self, config: RaycastConfig | None = None, quality: RenderQuality | None = None, name: str = "raycast"
    ) -> None:
        self.name = name
        self.config = config or RaycastConfig()
        self.quality = quality or RenderQuality()
        self._prepared_key: tuple | None = None
        self._prepared: PreparedScene | None = None
        self._look = lru_cache(maxsize=_LOOKS_CACHED)(self._sample_look)

    def _sample_look(self, seed: int, center: tuple[float, float, float]) -> RaycastAppearance:
        return sample_appearance(self.config, seed, np.asarray(center))

    def appearance(self, world: SimWorld, seed: int) -> RaycastAppearance:
        """The appearance of scene `seed` on this world's bench."""
        x, y, z = (float(v) for v in world.bench.world.workspace_center_m)
        return self._look(seed, (x, y, z))

    def scene(self, world: SimWorld, seed: int) -> RaycastScene:
        """The shapes and materials that scene `seed` of `world` is drawn from."""
        return self._prepare(world, seed).scene

    def _prepare(self, world: SimWorld, seed: int) -> PreparedScene:
        key = _state_key(world, seed)
        if key != self._prepared_key or self._prepared is None:
            appearance = self.appearance(world, seed)
            scene = build_scene(
                world,
                appearance.tools,
                appearance.needle,
                appearance.needle_taper_m,
                scene_drape(world, appearance.drape),
                appearance.drape_roughness,
                appearance.clutter,
            )
            spec = ShadowMapSpec(
                np.asarray(world.bench.world.workspace_center_m, float),
                self.quality.shadow_radius_m,
                self.quality.shadow_map_px,
            )
            self._prepared, self._prepared_key = prepare_scene(scene, appearance.lamps, spec), key
        return self._prepared

    def _surface(
        self, prepared: PreparedScene, origin: np.ndarray, dirs: np.ndarray, t: np.ndarray, index: np.ndarray
    ) -> SurfacePoints:
        """Shading inputs at the hits (every `index` >= 0) of rays from `origin` along `dirs` (N, 3)."""
        scene = prepared.scene
        points = origin + t[:, None] * dirs
        normals = normals_at(scene.shapes, index, points).astype(np.float32)
        rgb, metallic, roughness, f0 = (a[index] for a in prepared.material_arrays)
        table = index == scene.table_index
        if table.any():
            rgb[table] = scene.drape.albedo_at(points[table, :2])
            normals[table] = scene.drape.normal_at(points[table, :2])
        to_eye = (-dirs).astype(np.float32)
        normals[np.einsum("ij,ij->i", normals, to_eye) < 0] *= -1
        return SurfacePoints(points.astype(np.float32), normals, to_eye, rgb, metallic, roughness, f0)

    @staticmethod
    def _visibility(prepared: PreparedScene, points: np.ndarray) -> np.ndarray | None:
        if not prepared.shadow_maps:
            return None
        return np.stack([m.visibility(points) for m in prepared.shadow_maps], axis=1).astype(np.float32)

    def _radiance(
        self,
        prepared: PreparedScene,
        appearance: RaycastAppearance,
        origin: np.ndarray,
        dirs: np.ndarray,
        t: np.ndarray,
        index: np.ndarray,
    ) -> np.ndarray:
        """Radiance (N, 3) along rays (unit dirs (N, 3) from `origin`) that hit shapes `index` at `t`."""
        out = np.empty((len(dirs), 3), np.float32)
        hit = index >= 0
        out[~hit] = environment_radiance(appearance.environment, dirs[~hit].astype(np.float32))
        if hit.any():
            s = self._surface(prepared, origin, dirs[hit], t[hit], index[hit])
            out[hit] = shade(
                s, appearance.lamps, appearance.environment, self._visibility(prepared, s.position)
            )
        return out

    def _drape_lighting(
        self,
        prepared: PreparedScene,
        appearance: RaycastAppearance,
        origin: np.ndarray,
        rays: _Rays,
        u0: int,
        v0: int,
        w: int,
        h: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The drape's lighting on a grid of half the resolution, interpolated to the window's
        pixels (h, w): what multiplies its albedo (h, w, 3), what adds to it (h, w, 3), and
        where the interpolation had drape samples to draw on (h, w) bool."""
        hw, hh = w // DRAPE_LIGHTING_STEP + 2, h // DRAPE_LIGHTING_STEP + 2
        half = (DRAPE_LIGHTING_STEP - 1) / 2
        gv, gu = np.mgrid[0:hh, 0:hw] * DRAPE_LIGHTING_STEP
        dirs, _ = rays((gu.ravel() + u0 + half).astype(float), (gv.ravel() + v0 + half).astype(float))
        t, index = cast(prepared.scene.shapes, origin, dirs, 0.0)
        table = np.flatnonzero(index == prepared.scene.table_index)
        diffuse = np.zeros((hh * hw, 3), np.float32)
        specular = np.zeros((hh * hw, 3), np.float32)
        if table.size:
            s = self._surface(prepared, origin, dirs[table], t[table], index[table])
            diffuse[table], specular[table] = shade_parts(
                s, appearance.lamps, appearance.environment, self._visibility(prepared, s.position)
            )
        weight = np.zeros(hh * hw, np.float32)
        weight[table] = 1
        pv, pu = np.mgrid[0:h, 0:w].astype(np.float32)
        mx, my = (pu - half) / DRAPE_LIGHTING_STEP, (pv - half) / DRAPE_LIGHTING_STEP

        def up(a: np.ndarray) -> np.ndarray:
            return cv2.remap(a.reshape(hh, hw, -1), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)

        wsum = up(weight)
        safe = np.maximum(wsum, 1e-6)[..., None]
        return up(diffuse) / safe, up(specular) / safe, wsum > MIN_DRAPE_WEIGHT

    def render(
        self, world: SimWorld, model: CameraModel, roi: Roi | None = None, seed: int = 0
    ) -> RenderResult:
        """The image, z-depth (m; `far_m` where nothing is hit) and needle mask of window `roi`
        (the whole image if None) of camera `model`, scene `seed`'s appearance, focused at the
        workspace centre's depth plus the appearance's focus offset."""
        appearance = self.appearance(world, seed)
        centre = np.r_[world.bench.world.workspace_center_m, 1.0]
        focus = float((inv_T(model.T_world_camera) @ centre)[2]) + appearance.effects.focus_offset_m
        return self.draw(self._prepare(world, seed), appearance, model, roi, seed, focus)

    def draw(
        self,
        prepared: PreparedScene,
        appearance: RaycastAppearance,
        model: CameraModel,
        roi: Roi | None,
        seed: int,
        focus_m: float,
    ) -> RenderResult:
        """`render` of any prepared scene: its lamps and surroundings from `appearance`, the camera's
        effects from `appearance.effects` focused at `focus_m` (m), noise and sampling from `seed`."""
        roi = roi or model.full_roi
        scene = prepared.scene
        fx = appearance.effects
        margin = fx.margin_px
        u0 = (roi.u0 - margin) // JPEG_BLOCK_PX * JPEG_BLOCK_PX
        v0 = (roi.v0 - margin) // JPEG_BLOCK_PX * JPEG_BLOCK_PX
        w, h = roi.u0 + roi.width + margin - u0, roi.v0 + roi.height + margin - v0
        R, origin = model.T_world_camera[:3, :3], model.T_world_camera[:3, 3]

        def rays(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            cam = np.stack([(u - model.cx) / model.fx, (v - model.cy) / model.fy, np.ones_like(u)], axis=1)
            cam /= np.linalg.norm(cam, axis=1, keepdims=True)
            return cam @ R.T, cam[:, 2]

        vv, uu = np.mgrid[v0 : v0 + h, u0 : u0 + w]
        uu, vv = uu.ravel(), vv.ravel()
        dirs, dz = rays(uu.astype(float), vv.astype(float))
        t, index = cast(scene.shapes, origin, dirs, model.near_m)
        depth = np.where(index >= 0, np.minimum(t * dz, model.far_m), model.far_m).reshape(h, w)
        mask = (index == scene.needle_index).reshape(h, w)

        ids = index.reshape(h, w)
        edge = np.zeros((h, w), bool)
        across = ids[:, 1:] != ids[:, :-1]
        down = ids[1:, :] != ids[:-1, :]
        edge[:, 1:] |= across
        edge[:, :-1] |= across
        edge[1:, :] |= down
        edge[:-1, :] |= down
        if scene.needle_index >= 0:
            needle = scene.shapes[scene.needle_index]
            edge |= cone_mask(needle.bound_center, needle.bound_radius, origin, dirs).reshape(h, w)
        fine = cv2.dilate(edge.astype(np.uint8), np.ones((3, 3), np.uint8)).ravel().astype(bool)

        radiance = np.empty((h * w, 3), np.float32)
        drape = ~fine & (index == scene.table_index)
        other = ~fine & ~drape
        multiply, add, known = (
            a.reshape(h * w, -1)
            for a in self._drape_lighting(prepared, appearance, origin, rays, u0, v0, w, h)
        )
        known = known[:, 0] & drape
        if known.any():
            points = origin[:2] + t[known, None] * dirs[known, :2]
            radiance[known] = scene.drape.albedo_at(points) * multiply[known] + add[known]
        other |= drape & ~known
        radiance[other] = self._radiance(prepared, appearance, origin, dirs[other], t[other], index[other])
        pixels = np.flatnonzero(fine)
        if pixels.size:
            s = self.quality.supersampling
            rng = np.random.default_rng([seed, 1, roi.u0, roi.v0])
            grid = (np.arange(s) + 0.5) / s - 0.5
            ou, ov = (g.ravel() for g in np.meshgrid(grid, grid))
            jitter = rng.uniform(-0.5 / s, 0.5 / s, (pixels.size, s * s, 2))
            su = (uu[pixels, None] + ou + jitter[..., 0]).ravel()
            sv = (vv[pixels, None] + ov + jitter[..., 1]).ravel()
            sub_dirs, _ = rays(su, sv)
            sub_t, sub_index = cast(scene.shapes, origin, sub_dirs, model.near_m)
            sub = self._radiance(prepared, appearance, origin, sub_dirs, sub_t, sub_index)
            radiance[pixels] = sub.reshape(pixels.size, s * s, 3).mean(axis=1)

        noise = np.random.default_rng(
            [seed, zlib.crc32(model.name.encode()), roi.u0, roi.v0, roi.width, roi.height]
        )
        frame = Frame(u0, v0, model.cx, model.cy, (model.width, model.height))
        image = apply_effects(radiance.reshape(h, w, 3), depth, fx, frame, focus_m, noise)
        crop = (slice(roi.v0 - v0, roi.v0 - v0 + roi.height), slice(roi.u0 - u0, roi.u0 - u0 + roi.width))
        return RenderResult(
            np.ascontiguousarray(image[crop]), depth[crop].astype(np.float32), mask[crop].copy(), roi
        )
