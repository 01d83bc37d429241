"""The face planes of the convex hull of a small point set (a few to a few dozen points).

Every triple of points spans a candidate plane; the supporting ones (all points on one side,
within a tolerance) bound the hull, and those through the same points are one face. Each face
is refitted to all its points. Cost grows as the cube of the point count.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from houston.core.errors import ConfigError

__all__ = ["ON_PLANE_REL", "hull_planes"]

# Tolerance relative to the point set's size (its largest distance from the bounding box's
# centre): a point this close to a plane lies on it, and a triple whose third point is about this
# close to the line through the other two spans no plane.
ON_PLANE_REL = 1e-9
_TRIPLES_PER_CHUNK = 4096  # candidate planes tested at once, to bound the (K, chunk) products


def hull_planes(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals n (F, 3) and offsets b (F,) (m) of the faces of the convex hull of
    `points` (K, 3) (m): a point x is inside where n . x + b <= 0 for every face. One row per
    face, however many points lie on it. Raises ConfigError when the points span no volume."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 4:
        raise ConfigError(f"hull_planes: need points (K >= 4, 3); got shape {pts.shape}")
    centre = (pts.max(axis=0) + pts.min(axis=0)) / 2
    size = float(np.linalg.norm(pts - centre, axis=1).max())
    if size == 0.0 or np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)[-1] <= ON_PLANE_REL * size:
        raise ConfigError("hull_planes: the points are coplanar (they span no volume)")
    on_plane_m = ON_PLANE_REL * size
    triples = np.array(list(combinations(range(len(pts)), 3)))
    faces: dict[bytes, np.ndarray] = {}
    for start in range(0, len(triples), _TRIPLES_PER_CHUNK):
        i, j, k = triples[start : start + _TRIPLES_PER_CHUNK].T
        n = np.cross(pts[j] - pts[i], pts[k] - pts[i])
        length = np.linalg.norm(n, axis=1)
        spans = length > ON_PLANE_REL * size**2
        n = n[spans] / length[spans, None]
        signed = (pts - centre) @ n.T - np.einsum("tk,tk->t", pts[i[spans]] - centre, n)  # (K, T)
        supporting = (signed <= on_plane_m).all(axis=0) | (signed >= -on_plane_m).all(axis=0)
        for on in (np.abs(signed[:, supporting]) <= on_plane_m).T:
            faces.setdefault(on.tobytes(), on)
    normals, offsets = [], []
    inner = pts.mean(axis=0)
    for on in faces.values():
        face = pts[on]
        mid = face.mean(axis=0)
        n = np.linalg.svd(face - mid)[2][-1]
        if n @ (mid - inner) < 0:
            n = -n
        normals.append(n)
        offsets.append(-float(n @ mid))
    return np.array(normals), np.array(offsets)
