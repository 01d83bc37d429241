"""The 28 start configurations and the needle pose in the jaw."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.configurations import Curve, Grip, StartConfiguration, T_jaw_needle, grip_angle_rad
from houston.sim.needle import NEEDLES

DEPTH = 0.006


def test_there_are_28_distinct_configurations():
    configs = [StartConfiguration.from_id(i) for i in range(28)]
    assert len({(c.curve, c.grip, round(c.omega_rad, 6)) for c in configs}) == 28
    assert {c.curve for c in configs} == set(Curve)
    assert {c.grip for c in configs} == set(Grip)
    assert sorted({round(np.rad2deg(c.omega_rad)) for c in configs}) == [0, 30, 60, 90, 120, 150, 180]


@pytest.mark.parametrize("bad", [-1, 28, 1.5, True])
def test_unknown_ids_are_refused(bad):
    with pytest.raises(ConfigError):
        StartConfiguration.from_id(bad)


@pytest.mark.parametrize("config_id", range(28))
def test_the_grip_point_sits_between_the_jaws_with_the_wire_along_x(config_id):
    config = StartConfiguration.from_id(config_id)
    needle = NEEDLES[1]
    T = T_jaw_needle(config, needle, DEPTH)
    phi = grip_angle_rad(config, needle)
    p = T[:3, :3] @ needle.point(phi) + T[:3, 3]
    np.testing.assert_allclose(p, [0, 0, DEPTH], atol=1e-12)
    np.testing.assert_allclose(np.abs(T[:3, :3] @ needle.tangent(phi)), [1, 0, 0], atol=1e-12)


def test_toward_and_away_put_the_centre_on_opposite_sides():
    needle = NEEDLES[1]
    toward = T_jaw_needle(StartConfiguration.from_id(0), needle, DEPTH)[:3, 3]
    away = T_jaw_needle(StartConfiguration.from_id(14), needle, DEPTH)[:3, 3]
    assert toward[1] > 0 > away[1]


def test_inward_grip_is_30_degrees_from_the_end():
    needle = NEEDLES[1]
    end = grip_angle_rad(StartConfiguration.from_id(0), needle)
    inward = grip_angle_rad(StartConfiguration.from_id(7), needle)
    assert end - inward == pytest.approx(np.deg2rad(30))
