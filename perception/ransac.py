"""RANSAC circle of known radius in 3D: the paper's needle model.

Each iteration samples 3 points, fits their plane, and takes the 2 circles of radius r in that
plane through the first two; points within `inlier_radius_m` of a circle are its inliers.
Vectorised over iterations and seeded. The best circle is then refined by least squares on its
inliers (fixed radius), which the paper does not do; set `refine=False` for the plain method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError

__all__ = ["CircleFit", "RansacConfig", "circle_distances", "fit_circle"]


@dataclass(frozen=True)
class RansacConfig:
    """Iterations, inlier distance (m), seed, and whether to refine the winner."""

    iterations: int = 300
    inlier_radius_m: float = 0.001
    seed: int = 0
    refine: bool = True

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise ConfigError(f"ransac.iterations: must be >= 1, got {self.iterations}")
        if not self.inlier_radius_m > 0:
            raise ConfigError(f"ransac.inlier_radius_m: must be positive, got {self.inlier_radius_m}")


@dataclass(frozen=True)
class CircleFit:
    """A circle: centre (3,), unit normal (3,), radius (m); inlier mask over the points (N,)."""

    center: np.ndarray
    normal: np.ndarray
    radius_m: float
    inliers: np.ndarray

    @property
    def n_inliers(self) -> int:
        return int(self.inliers.sum())


def circle_distances(
    points: np.ndarray, center: np.ndarray, normal: np.ndarray, radius_m: float
) -> np.ndarray:
    """Distance (m) of each point (N, 3) to a circle (or of (C, 3) circles: (C, N))."""
    w = points[None, :, :] - np.atleast_2d(center)[:, None, :]
    n = np.atleast_2d(normal)[:, None, :]
    h = np.sum(w * n, axis=-1)
    in_plane = np.linalg.norm(w - h[..., None] * n, axis=-1)
    d = np.sqrt(h**2 + (in_plane - radius_m) ** 2)
    return d[0] if np.ndim(center) == 1 else d


def _candidates(points: np.ndarray, radius_m: float, cfg: RansacConfig) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(cfg.seed)
    idx = rng.integers(0, len(points), size=(cfg.iterations, 3))
    p1, p2, p3 = points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]]
    n = np.cross(p2 - p1, p3 - p1)
    n_norm = np.linalg.norm(n, axis=1)
    chord = p2 - p1
    half = np.linalg.norm(chord, axis=1) / 2
    valid = (n_norm > 1e-12) & (half > 1e-6) & (half < radius_m)
    n = n[valid] / n_norm[valid, None]
    chord, half, mid = chord[valid], half[valid], (p1[valid] + p2[valid]) / 2
    across = np.cross(n, chord / (2 * half[:, None]))
    offset = np.sqrt(radius_m**2 - half**2)[:, None] * across
    centers = np.concatenate([mid + offset, mid - offset])
    return centers, np.concatenate([n, n])


def _refine(points: np.ndarray, center: np.ndarray, normal: np.ndarray, radius_m: float, steps: int = 10):
    """Gauss-Newton on (centre, normal) minimising squared circle distances of `points`."""
    c, n = center.copy(), normal.copy()
    for _ in range(steps):
        t1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        w = points - c
        h = w @ n
        q = w - h[:, None] * n
        rho = np.maximum(np.linalg.norm(q, axis=1), 1e-12)
        q_hat = q / rho[:, None]
        d = np.maximum(np.sqrt(h**2 + (rho - radius_m) ** 2), 1e-12)
        # d(d)/d(centre) and d(d)/d(normal tilt along t1, t2), analytically.
        J_c = -(h[:, None] * n + (rho - radius_m)[:, None] * q_hat) / d[:, None]
        J_n = [h * ((w @ t) - (rho - radius_m) * (q_hat @ t)) / d for t in (t1, t2)]
        J = np.column_stack([J_c, *J_n])
        step, *_ = np.linalg.lstsq(J, -d, rcond=None)
        c = c + step[:3]
        n = n + step[3] * t1 + step[4] * t2
        n /= np.linalg.norm(n)
        if np.linalg.norm(step) < 1e-9:
            break
    return c, n


def fit_circle(points: np.ndarray, radius_m: float, cfg: RansacConfig | None = None) -> CircleFit | None:
    """Best circle of radius `radius_m` through points (N, 3), or None if no sample is valid."""
    cfg = cfg or RansacConfig()
    points = np.asarray(points, dtype=float)
    if len(points) < 3 or not radius_m > 0:
        return None
    centers, normals = _candidates(points, radius_m, cfg)
    if len(centers) == 0:
        return None
    counts = (circle_distances(points, centers, normals, radius_m) < cfg.inlier_radius_m).sum(axis=1)
    best = int(np.argmax(counts))
    center, normal = centers[best], normals[best]
    inliers = circle_distances(points, center, normal, radius_m) < cfg.inlier_radius_m
    if cfg.refine and inliers.sum() >= 5:
        c2, n2 = _refine(points[inliers], center, normal, radius_m)
        inliers2 = circle_distances(points, c2, n2, radius_m) < cfg.inlier_radius_m
        # The least-squares circle may trade a stray point at the band's edge for a far better fit.
        if inliers2.sum() >= 0.9 * inliers.sum():
            center, normal, inliers = c2, n2, inliers2
    return CircleFit(center, normal, float(radius_m), inliers)
