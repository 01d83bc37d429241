"""Appearance knobs of the scene: lighting, table texture, distractor objects (for perception data)."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError


@dataclass(frozen=True)
class SceneStyle:
    """Lighting (direction toward the light, colour, coefficients 0..1), table look and distractors.

    The defaults are the bench: a light grey drape (fine fabric grain, which stereo matching
    needs) under a diffuse overhead light, against which the steel needle has low contrast.
    """

    light_direction: tuple[float, float, float] = (0.3, -0.5, 1.0)
    light_color: tuple[float, float, float] = (1.0, 1.0, 1.0)
    light_distance_m: float = 2.0
    ambient: float = 0.55
    diffuse: float = 0.5
    specular: float = 0.6
    shadows: bool = False
    table_rgb: tuple[float, float, float] = (0.56, 0.57, 0.6)
    texture_seed: int | None = 1
    texture_contrast: float = 0.08
    distractors: int = 0
    distractor_seed: int = 0

    def __post_init__(self) -> None:
        if np.linalg.norm(self.light_direction) < 1e-9:
            raise ConfigError("style.light_direction: must be non-zero")
        for name in ("ambient", "diffuse", "specular", "texture_contrast"):
            value = getattr(self, name)
            if not 0.0 <= value <= 2.0:
                raise ConfigError(f"style.{name}: must be within 0..2, got {value!r}")
        if self.distractors < 0:
            raise ConfigError("style.distractors: must be >= 0")
        if self.light_distance_m <= 0:
            raise ConfigError("style.light_distance_m: must be positive")


def float3(values: Iterable[float]) -> tuple[float, float, float]:
    """Three numbers (an array of shape (3,), say) as a tuple of Python floats."""
    x, y, z = (float(v) for v in values)
    return x, y, z


def random_style(rng: np.random.Generator, max_distractors: int = 6) -> SceneStyle:
    """A domain-randomised style: light position/colour/intensity, textured table, distractors."""
    direction = rng.normal(size=3)
    direction[2] = abs(direction[2]) + 0.3
    tint = 1.0 - 0.25 * rng.random(3)
    return SceneStyle(
        light_direction=float3(direction),
        light_color=float3(tint),
        light_distance_m=float(rng.uniform(0.5, 3.0)),
        ambient=float(rng.uniform(0.3, 0.8)),
        diffuse=float(rng.uniform(0.2, 0.9)),
        specular=float(rng.uniform(0.2, 1.0)),
        shadows=bool(rng.random() < 0.3),
        table_rgb=float3(rng.uniform(0.15, 0.85, size=3)),
        texture_seed=int(rng.integers(1 << 30)),
        texture_contrast=float(rng.uniform(0.05, 0.5)),
        distractors=int(rng.integers(0, max_distractors + 1)),
        distractor_seed=int(rng.integers(1 << 30)),
    )


def table_texture(style: SceneStyle, size_px: int = 512) -> np.ndarray:
    """(size, size, 3) uint8 texture of the table: table_rgb with smooth mostly-grey noise
    (plain when `texture_seed` is None)."""
    base = np.broadcast_to(np.asarray(style.table_rgb), (size_px, size_px, 3))
    if style.texture_seed is None:
        return (base * 255).astype(np.uint8)
    rng = np.random.default_rng(style.texture_seed)
    noise = np.zeros((size_px, size_px, 3), dtype=np.float32)
    for cells, weight in ((4, 0.35), (16, 0.25), (64, 0.2), (size_px, 0.2)):
        grey = rng.normal(size=(cells, cells, 1)) * 0.8
        tint = rng.normal(size=(cells, cells, 3)) * 0.2
        layer = (grey + tint).astype(np.float32)
        noise += weight * cv2.resize(layer, (size_px, size_px), interpolation=cv2.INTER_CUBIC)
    img = np.clip(base + style.texture_contrast * noise, 0.0, 1.0)
    return (img * 255).astype(np.uint8)
