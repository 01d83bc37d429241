"""Physically based shading: Cook-Torrance (GGX distribution, Smith-Schlick masking, Schlick
Fresnel) under spherical area lights and an environment of sky, ground and bright lobes (lamps,
windows) that polished steel reflects.

Radiance is linear RGB (arbitrary units; the camera's exposure scales it). Directions are unit
(N, 3) world vectors; `roughness` is perceptual (GGX alpha = roughness²).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError

__all__ = [
    "DIELECTRIC_F0",
    "MIN_ROUGHNESS",
    "EnvLobe",
    "Environment",
    "Material",
    "PointLight",
    "SurfacePoints",
    "environment_irradiance",
    "environment_radiance",
    "shade",
    "shade_parts",
]

DIELECTRIC_F0 = 0.04
MIN_ROUGHNESS = 0.02
_EPS = 1e-6

RGB = tuple[float, float, float]


@dataclass(frozen=True)
class Material:
    """A surface: base colour (linear RGB 0..1; a metal's reflectance at normal incidence),
    metallic (0 dielectric .. 1 metal), perceptual roughness (0.02..1) and the dielectric
    specular reflectance at normal incidence (0..0.1)."""

    rgb: RGB
    metallic: float
    roughness: float
    f0: float = DIELECTRIC_F0

    def __post_init__(self) -> None:
        if not all(0 <= c <= 1 for c in self.rgb):
            raise ConfigError(f"material.rgb: must be within 0..1, got {self.rgb!r}")
        if not 0 <= self.metallic <= 1:
            raise ConfigError(f"material.metallic: must be within 0..1, got {self.metallic!r}")
        if not MIN_ROUGHNESS <= self.roughness <= 1:
            raise ConfigError(
                f"material.roughness: must be within {MIN_ROUGHNESS}..1, got {self.roughness!r}"
            )


@dataclass(frozen=True)
class PointLight:
    """A spherical lamp: centre (m, world), radius (m) and radiant intensity (RGB per steradian)."""

    position_m: RGB
    radius_m: float
    intensity: RGB


@dataclass(frozen=True)
class EnvLobe:
    """A bright patch of the surroundings: direction (unit, world), angular size (rad, the
    Gaussian's sigma) and radiance (RGB) at its centre."""

    direction: RGB
    width_rad: float
    radiance: RGB


@dataclass(frozen=True)
class Environment:
    """The surroundings at infinity: radiance (RGB) straight up and straight down, blended by
    the direction's z, plus bright lobes."""

    sky: RGB
    ground: RGB
    lobes: tuple[EnvLobe, ...] = ()


def environment_radiance(
    env: Environment, dirs: np.ndarray, roughness: np.ndarray | float = 0.0
) -> np.ndarray:
    """Radiance (N, 3) seen along directions (N, 3), blurred as a GGX lobe of that roughness
    (N,) reflects it: the lobes widen and dim so their power stays."""
    up = np.clip(0.5 + 0.5 * dirs[:, 2:3], 0, 1)
    out = np.asarray(env.ground, np.float32) * (1 - up) + np.asarray(env.sky, np.float32) * up
    alpha = np.square(np.maximum(np.asarray(roughness, np.float32), MIN_ROUGHNESS)).reshape(-1, 1)
    for lobe in env.lobes:
        sigma2 = lobe.width_rad**2 + alpha**2
        cos = dirs @ np.asarray(lobe.direction, np.float32)
        weight = (lobe.width_rad**2 / sigma2) * np.exp((cos[:, None] - 1.0) / sigma2)
        out = out + weight * np.asarray(lobe.radiance, np.float32)
    return out.astype(np.float32)


def environment_irradiance(env: Environment, normals: np.ndarray) -> np.ndarray:
    """Cosine-weighted average radiance (N, 3) over the hemisphere of each normal (N, 3); a
    Lambertian surface of albedo a reflects a times this."""
    up = np.clip(0.5 + 0.5 * normals[:, 2:3], 0, 1)
    out = np.asarray(env.ground, np.float32) * (1 - up) + np.asarray(env.sky, np.float32) * up
    for lobe in env.lobes:
        solid_angle = 2 * np.pi * lobe.width_rad**2
        cos = np.maximum(normals @ np.asarray(lobe.direction, np.float32), 0)[:, None]
        out = out + (solid_angle / np.pi) * cos * np.asarray(lobe.radiance, np.float32)
    return out.astype(np.float32)


@dataclass(frozen=True)
class SurfacePoints:
    """What shading needs at N points: positions, normals and unit vectors toward the eye
    (N, 3), base colour (N, 3), metallic, roughness and dielectric f0 (N,)."""

    position: np.ndarray
    normal: np.ndarray
    to_eye: np.ndarray
    rgb: np.ndarray
    metallic: np.ndarray
    roughness: np.ndarray
    f0: np.ndarray


def _fresnel(f0: np.ndarray, cos: np.ndarray) -> np.ndarray:
    return f0 + (1 - f0) * np.power(1 - np.clip(cos, 0, 1), 5)[:, None]


def shade_parts(
    s: SurfacePoints, lights: tuple[PointLight, ...], env: Environment, visibility: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The two parts of the outgoing radiance toward the eye: what multiplies the base colour
    (N, 3) and what adds to it (N, 3; specular reflection). `visibility` (N, L) is each lamp's
    unshadowed fraction (1 where None). Radiance = rgb * diffuse + specular, with `s.rgb` used
    only for the metals' reflectance, so a dielectric's diffuse part can be computed coarsely
    and multiplied by a finer texture."""
    metallic = s.metallic[:, None]
    f0 = s.f0[:, None] * (1 - metallic) + s.rgb * metallic
    alpha = np.square(np.maximum(s.roughness, MIN_ROUGHNESS))
    n_v = np.maximum(np.sum(s.normal * s.to_eye, axis=1), _EPS)
    k = alpha / 2
    g_v = n_v / (n_v * (1 - k) + k)
    diffuse = np.zeros_like(s.rgb)
    specular = np.zeros_like(s.rgb)
    for j, light in enumerate(lights):
        to_light = np.asarray(light.position_m, np.float32) - s.position
        dist2 = np.maximum(np.einsum("ij,ij->i", to_light, to_light), _EPS)
        inv_dist = 1.0 / np.sqrt(dist2)
        l_dir = to_light * inv_dist[:, None]
        n_l = np.maximum(np.einsum("ij,ij->i", s.normal, l_dir), 0)
        half = l_dir + s.to_eye
        half *= (1.0 / np.maximum(np.linalg.norm(half, axis=1), _EPS))[:, None]
        n_h = np.clip(np.einsum("ij,ij->i", s.normal, half), 0, 1)
        v_h = np.clip(np.einsum("ij,ij->i", s.to_eye, half), 0, 1)
        # A sphere lamp widens the highlight by its angular radius: D stays normalised, so a mirror
        # shows the lamp's own radiance, I / (pi R^2), over the lamp's disc.
        wide = np.minimum(alpha + light.radius_m * 0.5 * inv_dist, 1.0)
        a2 = wide**2
        D = a2 / (np.pi * np.square(n_h**2 * (a2 - 1) + 1))
        G = (n_l / (n_l * (1 - k) + k + _EPS)) * g_v
        F = _fresnel(f0, v_h)
        irradiance = n_l / dist2
        if visibility is not None:
            irradiance = irradiance * visibility[:, j]
        colour = np.asarray(light.intensity, np.float32)
        spec = (D * G / (4 * n_v * np.maximum(n_l, _EPS)) * irradiance)[:, None]
        specular += F * spec * colour
        diffuse += (1 - F) * (irradiance / np.pi)[:, None] * colour
    reflected = 2 * n_v[:, None] * s.normal - s.to_eye
    F_env = _fresnel(f0, n_v) * (1 - 0.5 * s.roughness[:, None])
    specular += F_env * environment_radiance(env, reflected, s.roughness)
    diffuse += (1 - F_env) * environment_irradiance(env, s.normal)
    diffuse *= 1 - metallic
    return diffuse.astype(np.float32), specular.astype(np.float32)


def shade(
    s: SurfacePoints, lights: tuple[PointLight, ...], env: Environment, visibility: np.ndarray | None = None
) -> np.ndarray:
    """Outgoing radiance (N, 3) toward the eye; `visibility` (N, L) is each lamp's unshadowed
    fraction (1 where None)."""
    diffuse, specular = shade_parts(s, lights, env, visibility)
    return s.rgb * diffuse + specular
