"""Exponential shadow maps: behind an occluder is dark, beside it lit, softly at the edge."""

import numpy as np

from houston.sim.raycast.geometry import Sphere, TableTop
from houston.sim.raycast.shading import PointLight
from houston.sim.raycast.shadows import ShadowMap, ShadowMapSpec


def test_a_ball_shadows_the_table_under_it():
    lamp = PointLight((0.0, 0.0, 0.5), 0.005, (1.0, 1.0, 1.0))
    ball = Sphere(np.array([0.0, 0.0, 0.05]), 0.01)
    shadow = ShadowMap(lamp, (TableTop(0.3, 0.3), ball), ShadowMapSpec(np.zeros(3), 0.1, 256))
    points = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.0, 0.0, 0.06]])
    lit = shadow.visibility(points)
    assert lit[0] < 0.05  # under the ball
    assert lit[1] > 0.95  # beside its shadow
    assert lit[2] > 0.95  # the ball's own top faces the lamp
    assert shadow.visibility(np.array([[0.5, 0.5, 0.0]]))[0] == 1.0  # outside the map


def test_a_large_lamp_softens_the_edge():
    ball = Sphere(np.array([0.0, 0.0, 0.05]), 0.01)
    edge = np.array([[x, 0.0, 0.0] for x in np.linspace(0.0, 0.03, 31)])
    sharp = ShadowMap(
        PointLight((0.0, 0.0, 0.5), 0.001, (1.0,) * 3),
        (TableTop(0.3, 0.3), ball),
        ShadowMapSpec(np.zeros(3), 0.1, 256),
    )
    soft = ShadowMap(
        PointLight((0.0, 0.0, 0.5), 0.08, (1.0,) * 3),
        (TableTop(0.3, 0.3), ball),
        ShadowMapSpec(np.zeros(3), 0.1, 256),
    )
    partial = lambda m: int(((m.visibility(edge) > 0.1) & (m.visibility(edge) < 0.9)).sum())  # noqa: E731
    assert partial(soft) > partial(sharp)
