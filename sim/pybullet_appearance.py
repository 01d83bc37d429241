"""Appearance knobs of the scene: lighting, table texture, distractor objects (for perception data)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError

__all__ = [
    "MAX_TOOL_TINT",
    "PATTERNS",
    "PybulletAppearance",
    "float3",
    "random_pybullet_appearance",
    "table_texture",
]


@dataclass(frozen=True)
class PybulletAppearance:
    """Lighting (direction toward the light, colour, coefficients 0..1), table appearance and distractors.

    The defaults are the bench: a light grey drape (fine fabric grain, which stereo matching
    needs) under a diffuse overhead light, against which the steel needle has low contrast.
    `texture_pattern` (a `PATTERNS` key) lays a woven or printed pattern over the grain;
    `tool_tint` multiplies the colours of the arms' links (shaft, wrist, jaws), 0..4 each.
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
    texture_pattern: str = "noise"
    tool_tint: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        if self.texture_pattern not in PATTERNS:
            raise ConfigError(
                f"style.texture_pattern: unknown {self.texture_pattern!r}; expected one of {sorted(PATTERNS)}"
            )
        if not all(0.0 <= t <= MAX_TOOL_TINT for t in self.tool_tint):
            raise ConfigError(f"style.tool_tint: each within 0..{MAX_TOOL_TINT}, got {self.tool_tint!r}")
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


MAX_TOOL_TINT = 4.0


def _no_pattern(size_px: int, rng: np.random.Generator) -> np.ndarray:
    return np.zeros((size_px, size_px), dtype=np.float32)


def _grid(size_px: int, rng: np.random.Generator) -> np.ndarray:
    """Printed grid lines (a cutting mat, a calibration sheet): +-1 on the lines, 0 between."""
    period = int(rng.integers(6, 40))
    width = int(rng.integers(1, max(2, period // 4)))
    idx = np.arange(size_px)
    on = (idx % period) < width
    return np.where(on[:, None] | on[None, :], float(rng.choice([-1.0, 1.0])), 0.0).astype(np.float32)


def _checker(size_px: int, rng: np.random.Generator) -> np.ndarray:
    period = int(rng.integers(4, 48))
    idx = np.arange(size_px) // period
    return np.where((idx[:, None] + idx[None, :]) % 2 == 0, 1.0, -1.0).astype(np.float32)


def _stripes(size_px: int, rng: np.random.Generator) -> np.ndarray:
    period = rng.uniform(3.0, 40.0)
    angle = rng.uniform(0.0, np.pi)
    yy, xx = np.mgrid[0:size_px, 0:size_px]
    phase = (xx * np.cos(angle) + yy * np.sin(angle)) * (2 * np.pi / period)
    return np.sign(np.sin(phase)).astype(np.float32)


def _weave(size_px: int, rng: np.random.Generator) -> np.ndarray:
    """A coarse woven cloth: alternating over-under threads."""
    period = int(rng.integers(2, 8))
    idx = np.arange(size_px) // period
    warp = np.sin(np.arange(size_px) * np.pi / period) ** 2
    over = (idx[:, None] + idx[None, :]) % 2 == 0
    return np.where(over, warp[None, :], warp[:, None]).astype(np.float32) * 2.0 - 1.0


# Patterns over the drape's grain: (size, rng) -> (size, size) in -1..1.
PATTERNS: dict[str, Callable[[int, np.random.Generator], np.ndarray]] = {
    "noise": _no_pattern,
    "grid": _grid,
    "checker": _checker,
    "stripes": _stripes,
    "weave": _weave,
}


def float3(values: Iterable[float]) -> tuple[float, float, float]:
    """Three numbers (an array of shape (3,), say) as a tuple of Python floats."""
    x, y, z = (float(v) for v in values)
    return x, y, z


def random_pybullet_appearance(rng: np.random.Generator, max_distractors: int = 6) -> PybulletAppearance:
    """A domain-randomised style: light position/colour/intensity, textured table, distractors."""
    direction = rng.normal(size=3)
    direction[2] = abs(direction[2]) + 0.3
    tint = 1.0 - 0.25 * rng.random(3)
    return PybulletAppearance(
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
        texture_pattern=str(rng.choice(list(PATTERNS))),
        tool_tint=_random_tint(rng),
    )


def _random_tint(rng: np.random.Generator) -> tuple[float, float, float]:
    """Half the time the bench's tools; else a grey or coloured multiplier (lighter or darker)."""
    if rng.random() < 0.5:
        return (1.0, 1.0, 1.0)
    grey = np.exp(rng.uniform(np.log(0.5), np.log(MAX_TOOL_TINT)))
    return float3(np.clip(grey * (1.0 + rng.uniform(-0.3, 0.3, 3)), 0.0, MAX_TOOL_TINT))


def table_texture(style: PybulletAppearance, size_px: int = 512) -> np.ndarray:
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
    pattern = PATTERNS[style.texture_pattern](size_px, rng)
    pattern_rgb = rng.uniform(0.5, 1.0) * rng.uniform(0.3, 1.0, 3).astype(np.float32)
    img = np.clip(base + style.texture_contrast * noise + pattern[..., None] * pattern_rgb * 0.5, 0.0, 1.0)
    return (img * 255).astype(np.uint8)
