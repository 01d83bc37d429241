"""Domain randomisation of the ray-cast renderer: the ranges (`RaycastConfig`) and one scene's
draw from them (`RaycastAppearance`): lamps, surroundings, materials, drape, clutter, camera effects.

An appearance is a pure function of (config, seed, workspace centre): both cameras of a stereo pair,
and every window of a frame, render the same appearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from houston.core.errors import ConfigError
from houston.sim.raycast.drape import PATTERNS, DrapeSpec
from houston.sim.raycast.effects import CameraEffects
from houston.sim.raycast.scene import CLUTTER_SHAPES, ClutterSpec, ToolMaterials
from houston.sim.raycast.shading import (
    MIN_ROUGHNESS,
    RGB,
    Environment,
    EnvLobe,
    Material,
    PointLight,
    SurfacePoints,
    shade,
)

__all__ = [
    "BENCH_APPEARANCE",
    "BENCH_GREY",
    "DRAPE_PALETTE",
    "RaycastAppearance",
    "RaycastConfig",
    "kelvin_rgb",
    "sample_appearance",
]

Span = tuple[float, float]
Count = tuple[int, int]

# Drape colours (linear RGB): surgical blue and green, grey, white, black, a cutting mat's green,
# a suturing pad's pink, beige.
DRAPE_PALETTE: tuple[RGB, ...] = (
    (0.045, 0.155, 0.35),
    (0.06, 0.19, 0.13),
    (0.30, 0.30, 0.31),
    (0.72, 0.72, 0.70),
    (0.02, 0.02, 0.025),
    (0.02, 0.12, 0.05),
    (0.70, 0.33, 0.33),
    (0.50, 0.40, 0.28),
)
_KELVIN_REFERENCE = 6600.0


def kelvin_rgb(kelvin: float) -> RGB:
    """Linear RGB (max 1) of a black body at `kelvin` (a fit good from 1000 K to 40000 K)."""
    t = kelvin / 100.0
    if kelvin <= _KELVIN_REFERENCE:
        r = 1.0
        g = 0.3901 * math.log(t) - 0.6318
        b = 0.0 if t <= 19 else 0.5432 * math.log(t - 10) - 1.1963
    else:
        r = 1.2929 * (t - 60) ** -0.1332
        g = 1.1298 * (t - 60) ** -0.0755
        b = 1.0
    srgb = np.clip([r, g, b], 0.0, 1.0)
    lin = srgb**2.2
    x, y, z = (float(v) for v in lin / lin.max())
    return x, y, z


@dataclass(frozen=True)
class RaycastConfig:
    """Ranges (lo, hi) every scene draws from, uniformly unless said otherwise.

    Lamps: count; distance (m) from the workspace centre; elevation (deg) above the table;
    radius (m); irradiance each gives the workspace centre; colour temperature (K).
    Surroundings: sky radiance; ground as a fraction of it; bright lobes (count, size in deg,
    radiance). Needle: roughness; reflectance (grey level of steel); length (m) of the point's
    taper. Tools: jaw and wrist roughness; shaft grey level (linear). Drape: pattern kinds; colour
    jitter; contrast; pattern scale (m); roughness; fold height (m) and wavelength (m). Clutter: count; size
    (m); distance (m) from the workspace centre. Camera: drape brightness after exposure (0..1);
    focus offset (m) from the workspace centre's depth; defocus radius at infinity (px); lens
    blur sigma (px); motion streak (px); vignetting; white-balance gain per channel; shot noise
    (variance per unit signal); read noise (sigma); probability of a Bayer sensor; gamma;
    S-curve contrast; JPEG quality and the probability that a frame is compressed.
    """

    lamps: Count = (1, 4)
    lamp_distance_m: Span = (0.25, 1.2)
    lamp_elevation_deg: Span = (25.0, 90.0)
    lamp_radius_m: Span = (0.01, 0.12)
    lamp_irradiance: Span = (0.3, 1.5)
    lamp_kelvin: Span = (2800.0, 7500.0)
    sky: Span = (0.05, 0.35)
    ground_fraction: Span = (0.1, 0.6)
    env_lobes: Count = (0, 4)
    env_lobe_deg: Span = (3.0, 25.0)
    env_lobe_radiance: Span = (0.5, 6.0)
    needle_roughness: Span = (0.05, 0.35)
    needle_reflectance: Span = (0.35, 0.75)
    needle_taper_m: Span = (0.0008, 0.003)
    tool_roughness: Span = (0.15, 0.5)
    shaft_grey: Span = (0.02, 0.15)
    drape_kinds: tuple[str, ...] = tuple(PATTERNS)
    drape_palette: tuple[RGB, ...] = DRAPE_PALETTE
    drape_jitter: float = 0.25
    drape_contrast: Span = (0.05, 0.6)
    drape_scale_m: Span = (0.001, 0.004)
    drape_roughness: Span = (0.45, 1.0)
    fold_height_m: Span = (0.0, 0.003)
    fold_wavelength_m: Span = (0.02, 0.12)
    clutter: Count = (0, 6)
    clutter_size_m: Span = (0.006, 0.03)
    clutter_distance_m: Span = (0.05, 0.2)
    exposure_grey: Span = (0.12, 0.45)
    focus_offset_m: Span = (-0.04, 0.04)
    aperture_px: Span = (0.0, 2.5)
    lens_sigma_px: Span = (0.25, 0.9)
    motion_px: Span = (0.0, 3.0)
    vignetting: Span = (0.0, 0.5)
    white_balance: Span = (0.88, 1.12)
    shot_noise: Span = (0.0002, 0.004)
    read_noise: Span = (0.001, 0.012)
    bayer_probability: float = 0.6
    gamma: Span = (1.8, 2.4)
    contrast: Span = (0.0, 0.4)
    jpeg_quality: Count = (55, 95)
    jpeg_probability: float = 0.8

    def __post_init__(self) -> None:
        unit = {
            "vignetting",
            "contrast",
            "exposure_grey",
            "needle_reflectance",
            "shaft_grey",
            "drape_contrast",
        }
        positive = {
            "lamp_distance_m",
            "lamp_kelvin",
            "gamma",
            "drape_scale_m",
            "fold_wavelength_m",
            "clutter_size_m",
        }
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.startswith("_") or not (isinstance(value, tuple) and len(value) == 2):
                continue
            if not all(isinstance(v, int | float) for v in value):
                continue
            lo, hi = value
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ConfigError(f"raycast.{f.name}: needs finite lo <= hi, got {value!r}")
            floor = MIN_ROUGHNESS if "roughness" in f.name else 0.0
            if f.name not in ("focus_offset_m",) and lo < floor:
                raise ConfigError(f"raycast.{f.name}: must be >= {floor}, got {value!r}")
            if f.name in positive and lo <= 0:
                raise ConfigError(f"raycast.{f.name}: must be positive, got {value!r}")
            if (f.name in unit or "roughness" in f.name) and hi > 1:
                raise ConfigError(f"raycast.{f.name}: must be within 0..1, got {value!r}")
        if not 1 <= self.jpeg_quality[0] <= self.jpeg_quality[1] <= 100:
            raise ConfigError(f"raycast.jpeg_quality: must be within 1..100, got {self.jpeg_quality!r}")
        for name in ("bayer_probability", "jpeg_probability", "drape_jitter"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"raycast.{name}: must be within 0..1, got {getattr(self, name)!r}")
        if not self.drape_kinds or any(k not in PATTERNS for k in self.drape_kinds):
            raise ConfigError(
                f"raycast.drape_kinds: must name some of {sorted(PATTERNS)}, got {self.drape_kinds!r}"
            )
        if not self.drape_palette:
            raise ConfigError("raycast.drape_palette: needs at least one colour")
        if self.lamps[0] < 1:
            raise ConfigError("raycast.lamps: needs at least one lamp")


@dataclass(frozen=True)
class RaycastAppearance:
    """One scene's appearance: lamps, surroundings, needle material and taper (m), tools, drape
    and its roughness, clutter and camera effects."""

    lamps: tuple[PointLight, ...]
    environment: Environment
    needle: Material
    needle_taper_m: float
    tools: ToolMaterials
    drape: DrapeSpec
    drape_roughness: float
    clutter: tuple[ClutterSpec, ...]
    effects: CameraEffects


def _u(rng: np.random.Generator, span: Span) -> float:
    return float(rng.uniform(span[0], span[1]))


def _n(rng: np.random.Generator, count: Count) -> int:
    return int(rng.integers(count[0], count[1] + 1))


def _vec3(values: np.ndarray) -> RGB:
    x, y, z = (float(v) for v in values)
    return x, y, z


def _rgb(values: np.ndarray) -> RGB:
    return _vec3(np.clip(values, 0.0, 1.0))


def _unit_from(azimuth: float, elevation: float) -> np.ndarray:
    return np.array(
        [
            math.cos(elevation) * math.cos(azimuth),
            math.cos(elevation) * math.sin(azimuth),
            math.sin(elevation),
        ]
    )


def _lamps(cfg: RaycastConfig, rng: np.random.Generator, center: np.ndarray) -> tuple[PointLight, ...]:
    out = []
    for _ in range(_n(rng, cfg.lamps)):
        direction = _unit_from(rng.uniform(0, 2 * np.pi), math.radians(_u(rng, cfg.lamp_elevation_deg)))
        dist = _u(rng, cfg.lamp_distance_m)
        colour = np.asarray(kelvin_rgb(_u(rng, cfg.lamp_kelvin)))
        intensity = colour * _u(rng, cfg.lamp_irradiance) * dist**2
        out.append(PointLight(_vec3(center + dist * direction), _u(rng, cfg.lamp_radius_m), _vec3(intensity)))
    return tuple(out)


def _environment(cfg: RaycastConfig, rng: np.random.Generator) -> Environment:
    tint = np.asarray(kelvin_rgb(_u(rng, cfg.lamp_kelvin)))
    sky = tint * _u(rng, cfg.sky)
    ground = sky * _u(rng, cfg.ground_fraction)
    lobes = []
    for _ in range(_n(rng, cfg.env_lobes)):
        d = _unit_from(rng.uniform(0, 2 * np.pi), math.asin(rng.uniform(-0.2, 1.0)))
        radiance = np.asarray(kelvin_rgb(_u(rng, cfg.lamp_kelvin))) * _u(rng, cfg.env_lobe_radiance)
        lobes.append(EnvLobe(_vec3(d), math.radians(_u(rng, cfg.env_lobe_deg)), _vec3(radiance)))
    return Environment(_rgb(sky), _rgb(ground), tuple(lobes))


def _drape(cfg: RaycastConfig, rng: np.random.Generator) -> DrapeSpec:
    palette = np.asarray(cfg.drape_palette)
    base = palette[rng.integers(len(palette))] * rng.uniform(1 - cfg.drape_jitter, 1 + cfg.drape_jitter, 3)
    other = palette[rng.integers(len(palette))]
    rgb2 = base + rng.uniform(0.3, 1.0) * (other - base)
    return DrapeSpec(
        kind=str(cfg.drape_kinds[rng.integers(len(cfg.drape_kinds))]),
        rgb=_rgb(base),
        rgb2=_rgb(rgb2),
        scale_m=_u(rng, cfg.drape_scale_m),
        contrast=_u(rng, cfg.drape_contrast),
        fold_height_m=_u(rng, cfg.fold_height_m),
        fold_wavelength_m=_u(rng, cfg.fold_wavelength_m),
        seed=int(rng.integers(1 << 30)),
    )


def _clutter(cfg: RaycastConfig, rng: np.random.Generator, center: np.ndarray) -> tuple[ClutterSpec, ...]:
    kinds = sorted(CLUTTER_SHAPES)
    out = []
    for _ in range(_n(rng, cfg.clutter)):
        kind = kinds[rng.integers(len(kinds))]
        metal = kind == "rod" and rng.random() < 0.5
        colour = np.full(3, rng.uniform(0.5, 0.8)) if metal else rng.uniform(0.02, 0.8, 3)
        material = Material(_rgb(colour), 1.0 if metal else 0.0, _u(rng, (0.2, 0.9)))
        dist, angle = _u(rng, cfg.clutter_distance_m), rng.uniform(0, 2 * np.pi)
        xy = (float(center[0] + dist * math.cos(angle)), float(center[1] + dist * math.sin(angle)))
        out.append(ClutterSpec(kind, _u(rng, cfg.clutter_size_m), xy, float(rng.uniform(0, np.pi)), material))
    return tuple(out)


def _exposure(
    lamps: tuple[PointLight, ...], env: Environment, drape: DrapeSpec, center: np.ndarray, grey: float
) -> float:
    """Exposure that shows a plain patch of the drape under the workspace centre at `grey`."""
    probe = np.array([[center[0], center[1], 0.0]], np.float32)
    up = np.array([[0.0, 0.0, 1.0]], np.float32)
    albedo = (np.asarray(drape.rgb) + np.asarray(drape.rgb2)) / 2
    s = SurfacePoints(
        probe,
        up,
        up,
        albedo[None].astype(np.float32),
        np.zeros(1, np.float32),
        np.ones(1, np.float32),
        np.zeros(1, np.float32),
    )
    luminance = float(shade(s, lamps, env)[0] @ np.array([0.2126, 0.7152, 0.0722]))
    return grey / max(luminance, 1e-6)


def _effects(cfg: RaycastConfig, rng: np.random.Generator, exposure: float) -> CameraEffects:
    jpeg = _n(rng, cfg.jpeg_quality)
    return CameraEffects(
        exposure=exposure,
        focus_offset_m=_u(rng, cfg.focus_offset_m),
        aperture_px=_u(rng, cfg.aperture_px),
        lens_sigma_px=_u(rng, cfg.lens_sigma_px),
        motion_px=_u(rng, cfg.motion_px),
        motion_angle_rad=float(rng.uniform(0, np.pi)),
        vignetting=_u(rng, cfg.vignetting),
        white_balance=_rgb(rng.uniform(cfg.white_balance[0], cfg.white_balance[1], 3)),
        shot_noise=_u(rng, cfg.shot_noise),
        read_noise=_u(rng, cfg.read_noise),
        bayer=bool(rng.random() < cfg.bayer_probability),
        gamma=_u(rng, cfg.gamma),
        contrast=_u(rng, cfg.contrast),
        jpeg_quality=jpeg if rng.random() < cfg.jpeg_probability else 0,
    )


def sample_appearance(cfg: RaycastConfig, seed: int, center: np.ndarray) -> RaycastAppearance:
    """The appearance of scene `seed` around the workspace centre (3,) (m)."""
    rng = np.random.default_rng([seed, 0x5EED])
    c = np.asarray(center, dtype=float)
    lamps = _lamps(cfg, rng, c)
    env = _environment(cfg, rng)
    steel = _u(rng, cfg.needle_reflectance) * rng.uniform(0.97, 1.03, 3)
    needle = Material(_rgb(steel), 1.0, _u(rng, cfg.needle_roughness))
    metal = np.full(3, rng.uniform(0.5, 0.8))
    tools = ToolMaterials(
        jaw=Material(_rgb(metal), 1.0, _u(rng, cfg.tool_roughness)),
        wrist=Material(_rgb(metal * 0.9), 1.0, _u(rng, cfg.tool_roughness)),
        shaft=Material(_rgb(np.full(3, _u(rng, cfg.shaft_grey))), 0.0, _u(rng, (0.25, 0.6))),
    )
    drape = _drape(cfg, rng)
    clutter = _clutter(cfg, rng, c)
    taper = _u(rng, cfg.needle_taper_m)
    effects = _effects(cfg, rng, _exposure(lamps, env, drape, c, _u(rng, cfg.exposure_grey)))
    roughness = _u(rng, cfg.drape_roughness)
    return RaycastAppearance(lamps, env, needle, taper, tools, drape, roughness, clutter, effects)


# The bench's own appearance, drawn by this renderer: the light grey drape (pybullet's table colour
# 0.57 as linear RGB), one or two lamps from above, no clutter, a mild camera. Against it, the
# full `RaycastConfig` ranges separate what an unseen appearance costs from what an unseen renderer does.
BENCH_GREY: RGB = (0.28, 0.29, 0.31)
BENCH_APPEARANCE = RaycastConfig(
    lamps=(1, 2),
    lamp_elevation_deg=(50.0, 90.0),
    lamp_kelvin=(5000.0, 6500.0),
    sky=(0.15, 0.3),
    env_lobes=(0, 2),
    drape_kinds=("mottled", "woven"),
    drape_palette=(BENCH_GREY,),
    drape_jitter=0.05,
    drape_contrast=(0.05, 0.2),
    fold_height_m=(0.0, 0.001),
    clutter=(0, 0),
    exposure_grey=(0.35, 0.55),
    aperture_px=(0.0, 1.0),
    motion_px=(0.0, 1.0),
    vignetting=(0.0, 0.2),
    white_balance=(0.97, 1.03),
    shot_noise=(0.0002, 0.001),
    read_noise=(0.001, 0.004),
    contrast=(0.0, 0.2),
    jpeg_quality=(85, 95),
    jpeg_probability=0.5,
)
