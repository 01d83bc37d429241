"""Convex hull face planes of small point sets: one outward plane per face, every point inside."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.raycast.hull import hull_planes

CUBE = np.array([[x, y, z] for x in (-1.0, 1.0) for y in (-1.0, 1.0) for z in (-1.0, 1.0)])
TOLERANCE = 1e-12


def sorted_rows(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    planes = np.round(np.c_[normals, offsets], 9) + 0.0  # + 0.0 turns -0.0 into 0.0
    return planes[np.lexsort(planes.T[::-1])]


def test_a_cube_has_its_six_faces():
    normals, offsets = hull_planes(0.02 * CUBE + np.array([0.1, -0.2, 0.3]))
    assert normals.shape == (6, 3) and offsets.shape == (6,)
    np.testing.assert_allclose(np.abs(normals).sum(axis=1), 1.0, atol=TOLERANCE)  # axis-aligned
    want = np.r_[np.eye(3), -np.eye(3)]
    got = sorted_rows(normals, offsets)
    np.testing.assert_allclose(got[:, :3], sorted_rows(want, np.zeros(6))[:, :3], atol=1e-9)
    # The face at +x is x = 0.12, at -x x = 0.08, and so on: n . centre + b = -0.02 for each.
    np.testing.assert_allclose(normals @ np.array([0.1, -0.2, 0.3]) + offsets, -0.02, atol=TOLERANCE)


def test_points_on_faces_and_edges_add_no_planes():
    on_faces = np.array([[0.0, 0.0, 1.0], [1.0, 0.3, -0.2], [0.5, -1.0, 0.0], [1.0, 1.0, 0.0]])
    inside = np.array([[0.1, 0.2, 0.3], [-0.5, 0.5, -0.5]])
    normals, _ = hull_planes(np.r_[CUBE, on_faces, inside])
    assert len(normals) == 6


def test_a_random_cloud_lies_inside_its_hull_and_each_face_touches_three_points():
    rng = np.random.default_rng(7)
    for count in (4, 12, 30):
        pts = rng.normal(size=(count, 3)) * 0.03
        normals, offsets = hull_planes(pts)
        np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=TOLERANCE)
        signed = pts @ normals.T + offsets  # (K, F)
        assert signed.max() <= TOLERANCE
        assert ((np.abs(signed) <= TOLERANCE).sum(axis=0) >= 3).all()
        assert len(normals) >= 4


def test_the_planes_match_scipys_hull():
    spatial = pytest.importorskip("scipy.spatial")
    rng = np.random.default_rng(3)
    for count in (5, 9, 25):
        pts = rng.normal(size=(count, 3)) * 0.01 + rng.normal(size=3)
        normals, offsets = hull_planes(pts)
        # scipy gives one (outward normal, offset) row per triangle; coplanar triangles repeat.
        theirs = np.unique(np.round(spatial.ConvexHull(pts).equations, 9), axis=0)
        np.testing.assert_allclose(sorted_rows(normals, offsets), sorted_rows(theirs[:, :3], theirs[:, 3]))
    normals, offsets = hull_planes(CUBE)
    theirs = np.unique(np.round(spatial.ConvexHull(CUBE).equations, 9) + 0.0, axis=0)
    np.testing.assert_allclose(sorted_rows(normals, offsets), sorted_rows(theirs[:, :3], theirs[:, 3]))


def test_flat_or_too_few_points_are_refused():
    with pytest.raises(ConfigError, match="coplanar"):
        hull_planes(CUBE * np.array([1.0, 1.0, 0.0]))
    with pytest.raises(ConfigError, match="K >= 4"):
        hull_planes(CUBE[:3])
