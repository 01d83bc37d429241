"""`RaycastRenderer`: the bench drawn without pybullet, for testing perception on images it was
not trained on.

One ray per pixel centre (ROS convention: pixel (u, v) is centred at u, v) gives the z-depth and
the needle mask; pixels at silhouette edges and every pixel whose ray passes the needle's bounds
are shaded again from `supersampling`² stratified rays and averaged. Shading is Cook-Torrance
under the appearance's lamps (with exponential shadow maps) and surroundings; the camera's effects
follow. What keeps still while a trial runs (the drape, clutter, the surroundings) is drawn once
per camera and look (`still_layer`) and only shadowed anew each frame; the moving tools and the
needle are cast and shaded every frame. A window is rendered with a margin that its blurs reach
into, on the frame's JPEG block grid, then cropped, so a window shows what the same pixels of the
whole frame show (up to noise).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.core.transforms import inv_T
from houston.sim.look import RAYCAST
from houston.sim.pinhole import CameraModel
from houston.sim.raycast.appearance import RaycastAppearance, RaycastConfig, sample_appearance
from houston.sim.raycast.effects import JPEG_BLOCK_PX, Frame, apply_effects
from houston.sim.raycast.geometry import Clusters, Shape, cast, culling_clusters
from houston.sim.raycast.pixels import MaterialArrays, pixel_rays, surface_points
from houston.sim.raycast.scene import Part, RaycastScene, build_scene, scene_drape
from houston.sim.raycast.shading import PointLight, environment_radiance, shade
from houston.sim.raycast.shadows import ShadowCaster, ShadowMap, ShadowMapSpec
from houston.sim.raycast.still_layer import STILL_PARTS, StillLayer, id_edges, supersample_offsets
from houston.sim.render_interface import DrawnWorld, RenderResult

__all__ = [
    "NEEDLE_BAND_MARGIN_PX",
    "NEEDLE_BAND_POINTS",
    "PreparedScene",
    "RaycastRenderer",
    "RenderQuality",
    "StillWork",
    "needle_band",
    "prepare_scene",
]

_LOOKS_CACHED = 64
# The needle's wire is looked for only near its centreline's image: this many points along it,
# and this margin (px) beyond the wire's own half-width (its silhouette, antialiased).
NEEDLE_BAND_POINTS = 64
NEEDLE_BAND_MARGIN_PX = 2.0
_SUBPIXEL_BITS = 4
_SUBPIXEL = 1 << _SUBPIXEL_BITS


@dataclass(frozen=True)
class RenderQuality:
    """Cost knobs: rays per side of a supersampled pixel, texels per side of a shadow map, and the
    radius (m) around the workspace centre that the shadow maps cover."""

    supersampling: int = 2
    shadow_map_px: int = 512
    shadow_radius_m: float = 0.15

    def __post_init__(self) -> None:
        if not 1 <= self.supersampling <= 8:
            raise ConfigError(f"quality.supersampling: must be within 1..8, got {self.supersampling!r}")
        if self.shadow_map_px < 16:
            raise ConfigError(f"quality.shadow_map_px: must be >= 16, got {self.shadow_map_px!r}")
        if self.shadow_radius_m <= 0:
            raise ConfigError("quality.shadow_radius_m: must be positive")


def needle_band(scene: RaycastScene, model: CameraModel, u0: int, v0: int, w: int, h: int) -> np.ndarray:
    """(h * w,) bool, row-major over pixels u0 .. u0 + w - 1, v0 .. v0 + h - 1: where the needle's
    wire may show (its centreline drawn as thick as the wire's nearest point shows it, plus
    `NEEDLE_BAND_MARGIN_PX` each side); every pixel if any of it is nearer than the near plane."""
    band = np.zeros((h, w), np.uint8)
    needle = scene.needle
    if needle is None:
        return band.ravel().astype(bool)
    T_camera_world = inv_T(model.T_world_camera)
    points = needle.centreline(NEEDLE_BAND_POINTS) @ T_camera_world[:3, :3].T + T_camera_world[:3, 3]
    z = points[:, 2]
    if z.min() - needle.wire <= model.near_m:
        return np.ones(h * w, bool)
    u = model.fx * points[:, 0] / z + model.cx - u0
    v = model.fy * points[:, 1] / z + model.cy - v0
    half_px = max(model.fx, model.fy) * needle.wire / (z.min() - needle.wire) + NEEDLE_BAND_MARGIN_PX
    reach = 4 * max(w, h)  # far outside the window: cv2 clips, it needs only stay an int
    polyline = np.round(np.clip(np.stack([u, v], 1), -reach, reach) * _SUBPIXEL).astype(np.int32)
    thickness = int(np.ceil(2 * half_px)) + 1
    cv2.polylines(band, [polyline], False, 1, thickness=thickness, lineType=cv2.LINE_8, shift=_SUBPIXEL_BITS)
    return band.ravel().astype(bool)


def _camera_key(model: CameraModel) -> tuple:
    return (model.name, model.T_world_camera.tobytes(), model.fx, model.fy, model.cx, model.cy, model.near_m)


@dataclass
class StillWork:
    """What one look's still shapes cost once: a shadow caster per lamp over them, and the still
    layer of each camera it is drawn through (made on the first draw)."""

    casters: tuple[ShadowCaster, ...]
    layers: dict[tuple, StillLayer] = field(default_factory=dict)


@dataclass(frozen=True)
class PreparedScene:
    """A scene's shapes, their materials as arrays, one shadow map per lamp, the tools (the
    moving shapes but the needle) and every shape but the needle, each with their indices in the
    scene, its look's still work, and the tools' and the solids' culling clusters; shared by every
    camera and window of one state."""

    scene: RaycastScene
    shadow_maps: tuple[ShadowMap, ...]
    material_arrays: MaterialArrays
    tools: tuple[Shape, ...]
    tools_index: np.ndarray
    solids: tuple[Shape, ...]
    solids_index: np.ndarray
    still: StillWork
    tools_clusters: Clusters
    solids_clusters: Clusters

    def cast(
        self, origin: np.ndarray, dirs: np.ndarray, near_m: float, needle_rows: np.ndarray, with_still: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """First hits (distance (N,) m, scene index (N,), -1: none) of rays from `origin` along
        `dirs` (N, 3) among the tools (and the still shapes if `with_still`), and the needle for
        rays `needle_rows` only (those that may meet it)."""
        if with_still:
            shapes, index, clusters = self.solids, self.solids_index, self.solids_clusters
        else:
            shapes, index, clusters = self.tools, self.tools_index, self.tools_clusters
        t, local = cast(shapes, origin, dirs, near_m, clusters)
        found = np.full(len(t), -1, np.int64)
        found[local >= 0] = index[local[local >= 0]]
        if self.scene.needle_index >= 0 and needle_rows.size:
            t_needle = self.scene.shapes[self.scene.needle_index].hit(origin, dirs[needle_rows], near_m)
            closer = t_needle < t[needle_rows]
            t[needle_rows[closer]] = t_needle[closer]
            found[needle_rows[closer]] = self.scene.needle_index
        return t, found

    def layer(
        self, appearance: RaycastAppearance, model: CameraModel, supersampling: int, seed: int
    ) -> StillLayer:
        """The still layer through `model` (made on first use, then kept with the look's work)."""
        key = _camera_key(model)  # the look's still work is already one seed's and one quality's
        if key not in self.still.layers:
            self.still.layers[key] = StillLayer(
                self.scene,
                self.material_arrays,
                appearance.lamps,
                self.still.casters,
                appearance.environment,
                model,
                supersampling,
                seed,
            )
        return self.still.layers[key]


def prepare_scene(
    scene: RaycastScene,
    lamps: tuple[PointLight, ...],
    spec: ShadowMapSpec,
    still: StillWork | None = None,
) -> PreparedScene:
    """A scene made ready to draw: materials gathered, a shadow map per lamp cast; `still` (the
    look's work on its still shapes, from an earlier state of the same look) is made here unless
    given."""
    parts = enumerate(scene.parts)
    still_shapes = tuple(s for s, part in zip(scene.shapes, scene.parts, strict=True) if part in STILL_PARTS)
    moving = tuple(s for s, part in zip(scene.shapes, scene.parts, strict=True) if part not in STILL_PARTS)
    tools_index = np.asarray([i for i, part in parts if part not in (*STILL_PARTS, Part.NEEDLE)], np.int64)
    solids_index = np.asarray([i for i in range(len(scene.shapes)) if i != scene.needle_index], np.int64)
    if still is None:
        still = StillWork(tuple(ShadowCaster(lamp, still_shapes, spec) for lamp in lamps))
    maps = tuple(caster.map(moving) for caster in still.casters)
    mats = scene.materials
    arrays = (
        np.asarray([m.rgb for m in mats], np.float32),
        np.asarray([m.metallic for m in mats], np.float32),
        np.asarray([m.roughness for m in mats], np.float32),
        np.asarray([m.f0 for m in mats], np.float32),
    )
    tools = tuple(scene.shapes[i] for i in tools_index)
    solids = tuple(scene.shapes[i] for i in solids_index)
    return PreparedScene(
        scene,
        maps,
        arrays,
        tools,
        tools_index,
        solids,
        solids_index,
        still,
        culling_clusters(tools),
        culling_clusters(solids),
    )


def _state_key(world: DrawnWorld, seed: int) -> tuple:
    """What a render of `world` depends on: the seed, every arm's true joints and jaw, the needle,
    the plate held."""
    arms = tuple((a.q_true.tobytes(), a.jaw_rad, a.T_world_base.tobytes()) for a in world.arms.values())
    plate = None if world.plate is None else world.plate.key
    return (seed, arms, world.T_world_needle().tobytes(), world.needle, world.bench.world.table_size_m, plate)


class RaycastRenderer:
    """Renders a world (a `DrawnWorld`, as `SimWorld` is) through any `CameraModel`, its appearance
    drawn from `config` by a seed; `name` is what reports call it."""

    name = RAYCAST

    def __init__(
        self, config: RaycastConfig | None = None, quality: RenderQuality | None = None, name: str = RAYCAST
    ) -> None:
        self.name = name
        self.config = config or RaycastConfig()
        self.quality = quality or RenderQuality()
        self._prepared_key: tuple | None = None
        self._prepared: PreparedScene | None = None
        self._still_key: tuple | None = None
        self._still: StillWork | None = None
        self._look = lru_cache(maxsize=_LOOKS_CACHED)(self._sample_look)

    def _sample_look(self, seed: int, center: tuple[float, float, float]) -> RaycastAppearance:
        return sample_appearance(self.config, seed, np.asarray(center))

    def appearance(self, world: DrawnWorld, seed: int) -> RaycastAppearance:
        """The appearance of scene `seed` on this world's bench."""
        x, y, z = (float(v) for v in world.bench.world.workspace_center_m)
        return self._look(seed, (x, y, z))

    def scene(self, world: DrawnWorld, seed: int) -> RaycastScene:
        """The shapes and materials that scene `seed` of `world` is drawn from."""
        return self._prepare(world, seed).scene

    def _prepare(self, world: DrawnWorld, seed: int) -> PreparedScene:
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
            look_key = (seed, world.bench.world.table_size_m, tuple(spec.center), self.quality)
            if look_key != self._still_key:
                self._still, self._still_key = None, look_key
            self._prepared = prepare_scene(scene, appearance.lamps, spec, self._still)
            self._still = self._prepared.still
            self._prepared_key = key
        return self._prepared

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
            s = surface_points(
                prepared.scene, prepared.material_arrays, origin, dirs[hit], t[hit], index[hit]
            )
            out[hit] = shade(
                s, appearance.lamps, appearance.environment, self._visibility(prepared, s.position)
            )
        return out

    def render(
        self,
        world: DrawnWorld,
        model: CameraModel,
        roi: Roi | None = None,
        seed: int = 0,
        frame: int | None = None,
    ) -> RenderResult:
        """The image, z-depth (m; `far_m` where nothing is hit) and needle mask of window `roi`
        (the whole image if None) of camera `model`, scene `seed`'s appearance, focused at the
        workspace centre's depth plus the appearance's focus offset; `frame` (none: drawn from
        the seed alone) picks the sensor noise and the sampling, as successive frames differ."""
        appearance = self.appearance(world, seed)
        centre = np.r_[world.bench.world.workspace_center_m, 1.0]
        focus = float((inv_T(model.T_world_camera) @ centre)[2]) + appearance.effects.focus_offset_m
        return self.draw(self._prepare(world, seed), appearance, model, roi, seed, focus, frame)

    def draw(
        self,
        prepared: PreparedScene,
        appearance: RaycastAppearance,
        model: CameraModel,
        roi: Roi | None,
        seed: int,
        focus_m: float,
        frame: int | None = None,
    ) -> RenderResult:
        """`render` of any prepared scene: its lamps and surroundings from `appearance`, the camera's
        effects from `appearance.effects` focused at `focus_m` (m), noise and sampling from `seed`
        (and `frame`, if given)."""
        roi = roi or model.full_roi
        scene = prepared.scene
        fx = appearance.effects
        margin = fx.margin_px
        u0 = (roi.u0 - margin) // JPEG_BLOCK_PX * JPEG_BLOCK_PX
        v0 = (roi.v0 - margin) // JPEG_BLOCK_PX * JPEG_BLOCK_PX
        w, h = roi.u0 + roi.width + margin - u0, roi.v0 + roi.height + margin - v0
        origin = model.T_world_camera[:3, 3]
        frame_key = [] if frame is None else [frame]

        vv, uu = np.mgrid[v0 : v0 + h, u0 : u0 + w]
        uu, vv = uu.ravel(), vv.ravel()
        dirs, dz = pixel_rays(model, uu.astype(float), vv.astype(float))
        still = prepared.layer(appearance, model, self.quality.supersampling, seed).pixels(u0, v0, w, h)
        band = needle_band(scene, model, u0, v0, w, h)
        band_rows = np.flatnonzero(band)
        moving_t, moving_index = prepared.cast(origin, dirs, model.near_m, band_rows, with_still=False)
        front = moving_t < still.t
        index = np.where(front, moving_index, still.index)
        t = np.where(front, moving_t, still.t)
        depth = np.where(index >= 0, np.minimum(t * dz, model.far_m), model.far_m).reshape(h, w)
        mask = (index == scene.needle_index).reshape(h, w)

        # The still shapes' own silhouettes are supersampled in their layer; here, the moving ones'.
        edge = id_edges(index.reshape(h, w), front.reshape(h, w))
        fine = cv2.dilate(edge.astype(np.uint8), np.ones((3, 3), np.uint8)).ravel().astype(bool) | band

        radiance = np.empty((h * w, 3), np.float32)
        behind = np.flatnonzero(~front & ~fine)
        radiance[behind] = still.lit(prepared.shadow_maps, behind)
        ahead = ~fine & front
        radiance[ahead] = self._radiance(prepared, appearance, origin, dirs[ahead], t[ahead], index[ahead])
        pixels = np.flatnonzero(fine)
        if pixels.size:
            s = self.quality.supersampling
            rng = np.random.default_rng([seed, 1, roi.u0, roi.v0, *frame_key])
            ou, ov = supersample_offsets(s, pixels.size, rng)
            sub_dirs, _ = pixel_rays(model, (uu[pixels, None] + ou).ravel(), (vv[pixels, None] + ov).ravel())
            sub_band = np.flatnonzero(np.repeat(band[pixels], s * s))
            sub_t, sub_index = prepared.cast(origin, sub_dirs, model.near_m, sub_band, with_still=True)
            sub = self._radiance(prepared, appearance, origin, sub_dirs, sub_t, sub_index)
            radiance[pixels] = sub.reshape(pixels.size, s * s, 3).mean(axis=1)

        noise = np.random.default_rng(
            [seed, zlib.crc32(model.name.encode()), roi.u0, roi.v0, roi.width, roi.height, *frame_key]
        )
        frame_px = Frame(u0, v0, model.cx, model.cy, (model.width, model.height))
        image = apply_effects(radiance.reshape(h, w, 3), depth, fx, frame_px, focus_m, noise)
        crop = (slice(roi.v0 - v0, roi.v0 - v0 + roi.height), slice(roi.u0 - u0, roi.u0 - u0 + roi.width))
        return RenderResult(
            np.ascontiguousarray(image[crop]), depth[crop].astype(np.float32), mask[crop].copy(), roi
        )
