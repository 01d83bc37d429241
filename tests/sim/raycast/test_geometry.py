"""Rays against the analytic shapes: distances, normals and the nearest of several."""

import numpy as np
import pytest

from houston.core.transforms import make_T, rot_x
from houston.sim.raycast.geometry import (
    NO_HIT,
    ConvexPolyhedron,
    Cylinder,
    NeedleArc,
    Sphere,
    TableTop,
    cast,
    cone_mask,
    normals_at,
)

ORIGIN = np.array([0.0, 0.0, 1.0])
DOWN = np.array([[0.0, 0.0, -1.0]])


def toward(points: np.ndarray, origin: np.ndarray = ORIGIN) -> np.ndarray:
    d = np.asarray(points, float) - origin
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_sphere_hit_distance_and_normal():
    sphere = Sphere(np.array([0.0, 0.0, 0.2]), 0.05)
    t = sphere.hit(ORIGIN, DOWN)
    assert t[0] == pytest.approx(0.75)
    assert sphere.hit(ORIGIN, np.array([[0.0, 1.0, 0.0]]))[0] == NO_HIT
    n = sphere.normal(ORIGIN + t[:, None] * DOWN)
    np.testing.assert_allclose(n, [[0.0, 0.0, 1.0]], atol=1e-12)


def test_cylinder_side_and_cap():
    # Axis along world x (the frame's z turned onto x), radius 1 cm, from x = -0.1 to 0.1.
    T = make_T(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]))
    cyl = Cylinder(T, 0.01, -0.1, 0.1)
    t = cyl.hit(ORIGIN, DOWN)
    assert t[0] == pytest.approx(0.99)
    np.testing.assert_allclose(cyl.normal(ORIGIN + t[:, None] * DOWN), [[0.0, 0.0, 1.0]], atol=1e-9)
    side_origin = np.array([1.0, 0.0, 0.0])
    t_cap = cyl.hit(side_origin, np.array([[-1.0, 0.0, 0.0]]))
    assert t_cap[0] == pytest.approx(0.9)
    np.testing.assert_allclose(cyl.normal(np.array([[0.1, 0.0, 0.0]])), [[1.0, 0.0, 0.0]], atol=1e-9)
    assert cyl.hit(ORIGIN, toward(np.array([[0.2, 0.0, 0.0]])))[0] == NO_HIT  # beyond the cap


def test_convex_polyhedron_is_a_box_here():
    corners = np.array([[x, y, z] for x in (-0.01, 0.01) for y in (-0.02, 0.02) for z in (0.0, 0.03)])
    box = ConvexPolyhedron(corners)
    t = box.hit(ORIGIN, DOWN)
    assert t[0] == pytest.approx(0.97)
    np.testing.assert_allclose(box.normal(np.array([[0.0, 0.0, 0.03]])), [[0.0, 0.0, 1.0]], atol=1e-9)
    assert box.hit(ORIGIN, toward(np.array([[0.05, 0.0, 0.0]])))[0] == NO_HIT


def test_table_top_is_seen_from_above_only():
    table = TableTop(0.25, 0.25)
    assert table.hit(ORIGIN, DOWN)[0] == pytest.approx(1.0)
    assert table.hit(np.array([0.0, 0.0, -1.0]), -DOWN)[0] == NO_HIT
    assert table.hit(ORIGIN, toward(np.array([[0.3, 0.0, 0.0]])))[0] == NO_HIT  # off the edge


def test_needle_arc_hits_the_wire_where_its_field_says():
    needle = NeedleArc(make_T(rot_x(0.3), np.array([0.0, 0.0, 0.1])), 0.0125, 0.0004, 2 * np.pi * 3 / 8, 0.0)
    angles = np.linspace(0.2, needle.arc - 0.2, 7)
    centre_local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1) * needle.radius
    centres = centre_local @ needle.T[:3, :3].T + needle.T[:3, 3]
    dirs = toward(centres)
    t = needle.hit(ORIGIN, dirs)
    distance = np.linalg.norm(centres - ORIGIN, axis=1)
    tangents = np.stack([-np.sin(angles), np.cos(angles), np.zeros_like(angles)], 1) @ needle.T[:3, :3].T
    sin_to_axis = np.linalg.norm(np.cross(dirs, tangents), axis=1)
    # A ray through the wire's axis meets the tube wire / sin(angle to the axis) before it.
    np.testing.assert_allclose(t, distance - needle.wire / sin_to_axis, atol=3e-6)
    points = ORIGIN + t[:, None] * dirs
    assert np.abs(needle.distance(points)).max() < 2e-6
    n = needle.normal(points)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-9)
    # ... where the normal is the eye's direction without its part along the axis.
    np.testing.assert_allclose(np.sum(n * -dirs, axis=1), sin_to_axis, atol=1e-3)


def test_needle_point_tapers_and_ends_at_the_tip():
    needle = NeedleArc(np.eye(4), 0.0125, 0.0004, 2.0, taper_m=0.002)
    assert needle.wire_radius(np.array([0.0]))[0] == pytest.approx(0.05 * 0.0004)
    assert needle.wire_radius(np.array([0.5]))[0] == pytest.approx(0.0004)
    beyond_tip = needle.distance(np.array([[0.0125, -0.001, 0.0]]))
    assert beyond_tip[0] == pytest.approx(0.001 - 0.05 * 0.0004, abs=1e-9)


def test_cast_picks_the_nearest_and_names_it():
    near = Sphere(np.array([0.0, 0.0, 0.5]), 0.01)
    far = Sphere(np.array([0.0, 0.0, 0.2]), 0.05)
    table = TableTop(1.0, 1.0)
    dirs = np.vstack([DOWN, toward(np.array([[0.1, 0.0, 0.0]])), toward(np.array([[5.0, 0.0, 0.9]]))])
    t, index = cast((table, far, near), ORIGIN, dirs)
    assert index.tolist() == [2, 0, -1]
    assert t[0] == pytest.approx(0.49) and t[2] == NO_HIT
    n = normals_at((table, far, near), index, ORIGIN + np.where(np.isfinite(t), t, 0)[:, None] * dirs)
    np.testing.assert_allclose(n[:2], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]], atol=1e-9)


def test_cone_mask_keeps_exactly_the_rays_that_can_reach_a_sphere():
    rng = np.random.default_rng(0)
    dirs = rng.normal(size=(2000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    sphere = Sphere(np.array([0.3, 0.1, 0.4]), 0.2)
    hits = np.isfinite(sphere.hit(ORIGIN, dirs))
    mask = cone_mask(sphere.bound_center, sphere.bound_radius, ORIGIN, dirs)
    assert (mask == hits).all() and hits.any()
