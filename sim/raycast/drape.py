"""What lies on the table: procedural drape textures (woven cloth, a cutting mat with grid lines,
a foam suturing pad, mottled cloth, paper) with folds, sampled at table points.

The texture covers the table top (|x| <= half_x, |y| <= half_y, metres) at `TEXEL_M` per texel;
albedo is linear RGB in 0..1. Folds are a smooth height field (m) that tilts the shading normal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from houston.core.errors import ConfigError

__all__ = [
    "GRID_BOLD_M",
    "GRID_LINE_M",
    "GRID_M",
    "PATTERNS",
    "TEXEL_M",
    "DrapeSpec",
    "DrapeTexture",
    "drape_texture",
]

TEXEL_M = 0.0003
# Cutting-mat grid: thin lines every GRID_M, bold ones every GRID_BOLD_M (m).
GRID_M = 0.01
GRID_BOLD_M = 0.05
GRID_LINE_M = 0.0004
_CACHED_TEXTURES = 4
_REMAP_COLUMNS = 1024


@dataclass(frozen=True)
class DrapeSpec:
    """One drape: pattern `kind` (a `PATTERNS` name), main and second colour (linear RGB 0..1),
    pattern scale (m: thread pitch, speckle size), contrast (0..1), fold height (m) and fold
    wavelength (m), and the seed of its noise."""

    kind: str
    rgb: tuple[float, float, float]
    rgb2: tuple[float, float, float]
    scale_m: float
    contrast: float
    fold_height_m: float
    fold_wavelength_m: float
    seed: int

    def __post_init__(self) -> None:
        if self.kind not in PATTERNS:
            raise ConfigError(f"drape.kind: unknown {self.kind!r}; expected one of {sorted(PATTERNS)}")
        if not (self.scale_m > 0 and self.fold_wavelength_m > 0 and self.fold_height_m >= 0):
            raise ConfigError("drape: scale_m and fold_wavelength_m must be positive, fold_height_m >= 0")
        if not 0 <= self.contrast <= 1:
            raise ConfigError(f"drape.contrast: must be within 0..1, got {self.contrast!r}")


def _smooth_noise(
    rng: np.random.Generator, shape: tuple[int, int], cell_px: float, channels: int = 1
) -> np.ndarray:
    """(H, W, channels) float32 noise of unit-ish amplitude, smooth over `cell_px` texels."""
    h, w = shape
    gh, gw = max(2, round(h / cell_px) + 2), max(2, round(w / cell_px) + 2)
    grid = rng.normal(size=(gh, gw, channels)).astype(np.float32)
    out = cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
    return out.reshape(h, w, channels)


def _coords(shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Table coordinates (m) of each texel, (H, W) each."""
    h, w = shape
    return np.meshgrid(np.arange(w, dtype=np.float32) * TEXEL_M, np.arange(h, dtype=np.float32) * TEXEL_M)


def _woven(spec: DrapeSpec, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Threads over and under: a checker of warp and weft with fibre noise (mix weight of rgb2)."""
    x, y = _coords(shape)
    phase = 2 * np.pi / spec.scale_m
    weave = 0.5 + 0.5 * np.sin(phase * x) * np.sin(phase * y)
    fibre = _smooth_noise(rng, shape, 1.5)[..., 0]
    return np.clip(weave + 0.3 * fibre, 0, 1)


def _mottled(spec: DrapeSpec, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Dyed cloth: blotches over several scales."""
    cells = spec.scale_m / TEXEL_M
    layers = sum(w * _smooth_noise(rng, shape, cells * s)[..., 0] for s, w in ((40, 0.5), (8, 0.3), (1, 0.2)))
    return np.clip(0.5 + 0.5 * layers, 0, 1)


def _cutting_mat(spec: DrapeSpec, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A self-healing mat: plain with thin grid lines (rgb2) every 10 mm, bold ones every 50 mm."""
    x, y = _coords(shape)
    offset = rng.uniform(0, GRID_M, 2)

    def lines(v: np.ndarray, pitch: float, width: float) -> np.ndarray:
        d = np.abs(np.mod(v + pitch / 2, pitch) - pitch / 2)
        return np.clip(1.0 - d / width, 0, 1)

    thin = np.maximum(lines(x + offset[0], GRID_M, GRID_LINE_M), lines(y + offset[1], GRID_M, GRID_LINE_M))
    bold = np.maximum(
        lines(x + offset[0], GRID_BOLD_M, 2 * GRID_LINE_M), lines(y + offset[1], GRID_BOLD_M, 2 * GRID_LINE_M)
    )
    wear = 0.1 * _smooth_noise(rng, shape, 4)[..., 0]
    return np.clip(np.maximum(thin, bold) + wear, 0, 1)


def _foam(spec: DrapeSpec, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """A silicone or foam suturing pad: fine speckle and pores."""
    cells = spec.scale_m / TEXEL_M
    speckle = _smooth_noise(rng, shape, max(cells, 1.0))[..., 0]
    pores = (_smooth_noise(rng, shape, max(cells / 2, 1.0))[..., 0] > 2.0).astype(np.float32)
    return np.clip(0.5 + 0.25 * speckle + pores, 0, 1)


def _paper(spec: DrapeSpec, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
    """Paper or gauze: nearly plain with fibres."""
    fibres = _smooth_noise(rng, shape, 1.0)[..., 0] * 0.3 + _smooth_noise(rng, shape, 12.0)[..., 0] * 0.3
    return np.clip(0.5 + fibres, 0, 1)


PATTERNS: dict[str, Callable[[DrapeSpec, np.random.Generator, tuple[int, int]], np.ndarray]] = {
    "woven": _woven,
    "mottled": _mottled,
    "cutting_mat": _cutting_mat,
    "foam": _foam,
    "paper": _paper,
}


class DrapeTexture:
    """A drape's albedo (H, W, 3) and fold height (H, W) over a table of half sizes (m)."""

    def __init__(self, spec: DrapeSpec, half_x_m: float, half_y_m: float) -> None:
        self.spec = spec
        self.half = (half_x_m, half_y_m)
        shape = (round(2 * half_y_m / TEXEL_M), round(2 * half_x_m / TEXEL_M))
        rng = np.random.default_rng(spec.seed)
        mix = PATTERNS[spec.kind](spec, rng, shape)[..., None] * spec.contrast
        a, b = np.asarray(spec.rgb, np.float32), np.asarray(spec.rgb2, np.float32)
        self.albedo = np.clip(a * (1 - mix) + b * mix, 0, 1).astype(np.float32)
        cells = spec.fold_wavelength_m / TEXEL_M
        height = _smooth_noise(rng, shape, cells)[..., 0] * np.float32(spec.fold_height_m)
        gy, gx = np.gradient(height, TEXEL_M)
        self.slope = np.stack([gx, gy], -1).astype(np.float32)

    def _sample(self, image: np.ndarray, xy: np.ndarray) -> np.ndarray:
        """Bilinear samples (N, C) of a texel image at table points (N, 2) (m)."""
        n = len(xy)
        rows = -(-n // _REMAP_COLUMNS)  # OpenCV's remap takes maps of fewer than 32767 rows
        maps = np.zeros((2, rows * _REMAP_COLUMNS), np.float32)
        maps[0, :n] = (xy[:, 0] + self.half[0]) / TEXEL_M
        maps[1, :n] = (xy[:, 1] + self.half[1]) / TEXEL_M
        mx, my = maps.reshape(2, rows, _REMAP_COLUMNS)
        out = cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
        return out.reshape(rows * _REMAP_COLUMNS, -1)[:n]

    def albedo_at(self, xy: np.ndarray) -> np.ndarray:
        """Albedo (N, 3) at table points (N, 2) (m)."""
        return self._sample(self.albedo, xy)

    def normal_at(self, xy: np.ndarray) -> np.ndarray:
        """Shading normals (N, 3) of the folded drape at table points (N, 2) (m)."""
        slope = self._sample(self.slope, xy)
        n = np.concatenate([-slope, np.ones((len(xy), 1), np.float32)], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)


@lru_cache(maxsize=_CACHED_TEXTURES)
def drape_texture(spec: DrapeSpec, half_x_m: float, half_y_m: float) -> DrapeTexture:
    """The texture of a drape, built once per spec and table size (a few recent ones are kept)."""
    return DrapeTexture(spec, half_x_m, half_y_m)
