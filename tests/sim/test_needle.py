"""Needle geometry and meshes."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.needle import NEEDLES, NeedleSpec, needle_by_id


@pytest.mark.parametrize("needle_id", sorted(NEEDLES))
def test_mesh_is_a_closed_tube_of_the_right_volume(needle_id):
    spec = needle_by_id(needle_id)
    mesh = spec.mesh()
    assert mesh.is_watertight
    expected = np.pi * (spec.wire_diameter_m / 2) ** 2 * spec.radius_m * spec.arc_rad
    assert mesh.volume == pytest.approx(expected, rel=0.1)
    radial = np.linalg.norm(mesh.vertices[:, :2], axis=1)
    assert radial.max() <= spec.radius_m + spec.wire_diameter_m / 2 + 1e-9


def test_catalogue_radii():
    assert [NEEDLES[i].radius_m for i in (1, 2, 3, 4)] == [0.0125, 0.0175, 0.0125, 0.0075]
    assert NEEDLES[3].appearance != NEEDLES[1].appearance
    assert all(n.arc_fraction == pytest.approx(3 / 8) for n in NEEDLES.values())


def test_centreline_and_tangent():
    spec = NEEDLES[1]
    pts = spec.centreline(50)
    np.testing.assert_allclose(np.linalg.norm(pts, axis=1), spec.radius_m)
    np.testing.assert_allclose(pts[0], [spec.radius_m, 0, 0])
    a = 0.7
    numeric = (spec.point(a + 1e-6) - spec.point(a)) / 1e-6
    np.testing.assert_allclose(spec.tangent(a), numeric / np.linalg.norm(numeric), atol=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"radius_m": -0.01}, "radius_m"),
        ({"wire_diameter_m": 0.0}, "wire_diameter_m"),
        ({"arc_fraction": 1.5}, "arc_fraction"),
    ],
)
def test_bad_needle_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"needle\.{field}"):
        NeedleSpec(**kwargs)


def test_unknown_needle_id():
    with pytest.raises(ConfigError, match="unknown id 7"):
        needle_by_id(7)
