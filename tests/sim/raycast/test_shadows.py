"""Exponential shadow maps: behind an occluder is dark, beside it lit, softly at the edge."""

import numpy as np

from houston.sim.raycast.geometry import Sphere, TableTop
from houston.sim.raycast.shading import PointLight
from houston.sim.raycast.shadows import ShadowCaster, ShadowMapSpec


def test_a_ball_shadows_the_table_under_it():
    lamp = PointLight((0.0, 0.0, 0.5), 0.005, (1.0, 1.0, 1.0))
    ball = Sphere(np.array([0.0, 0.0, 0.05]), 0.01)
    shadow = ShadowCaster(lamp, (TableTop(0.3, 0.3), ball), ShadowMapSpec(np.zeros(3), 0.1, 256)).map(())
    points = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 0.06]])
    lit = shadow.visibility(points)
    assert lit[0] < 0.05  # under the ball
    assert lit[1] > 0.95  # beside its shadow
    assert lit[2] > 0.95  # the ball's own top faces the lamp
    assert shadow.visibility(np.array([[0.5, 0.5, 0.0]]))[0] == 1.0  # outside the map


def test_a_large_lamp_softens_the_edge():
    ball = Sphere(np.array([0.0, 0.0, 0.05]), 0.01)
    edge = np.array([[x, 0.0, 0.0] for x in np.linspace(0.0, 0.03, 31)])
    sharp, soft = (
        ShadowCaster(
            PointLight((0.0, 0.0, 0.5), r, (1.0,) * 3), shapes, ShadowMapSpec(np.zeros(3), 0.1, 256)
        ).map(())
        for r, shapes in ((0.001, (TableTop(0.3, 0.3), ball)), (0.08, (TableTop(0.3, 0.3), ball)))
    )
    partial = lambda m: int(((m.visibility(edge) > 0.1) & (m.visibility(edge) < 0.9)).sum())  # noqa: E731
    assert partial(soft) > partial(sharp)


def test_moving_shapes_cast_on_their_texels_as_if_cast_with_the_rest():
    """A map of the static table plus a moving ball and rod equals the map cast of all at once."""
    lamp = PointLight((0.05, -0.03, 0.45), 0.01, (1.0,) * 3)
    spec = ShadowMapSpec(np.zeros(3), 0.1, 128)
    table = TableTop(0.3, 0.3)
    moving = (Sphere(np.array([0.02, 0.01, 0.05]), 0.008), Sphere(np.array([-0.06, 0.04, 0.02]), 0.004))
    split = ShadowCaster(lamp, (table,), spec).map(moving)
    whole = ShadowCaster(lamp, (table, *moving), spec).map(())
    np.testing.assert_allclose(split.moments, whole.moments)
    assert split.moments.min() < whole.moments.max()  # the balls do shadow the map
    assert ShadowCaster(lamp, (table,), spec).texels(moving).size < 128 * 128 / 4  # and only there
