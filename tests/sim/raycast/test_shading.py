"""Cook-Torrance shading: the Lambertian and mirror limits and the surroundings."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.raycast.shading import (
    DIELECTRIC_F0,
    MIN_ROUGHNESS,
    Environment,
    EnvLobe,
    Material,
    PointLight,
    SurfacePoints,
    environment_irradiance,
    environment_radiance,
    shade,
    shade_parts,
)

DARK = Environment((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
UP = np.array([[0.0, 0.0, 1.0]], np.float32)


def surface(rgb, metallic, roughness, to_eye=UP, f0=DIELECTRIC_F0):
    one = np.ones(1, np.float32)
    return SurfacePoints(
        np.zeros((1, 3), np.float32),
        UP,
        np.asarray(to_eye, np.float32),
        np.asarray([rgb], np.float32),
        one * metallic,
        one * roughness,
        one * f0,
    )


def test_a_matte_patch_under_a_lamp_above_is_lambertian():
    lamp = PointLight((0.0, 0.0, 0.5), 0.001, (2.0, 2.0, 2.0))
    s = surface((0.5, 0.5, 0.5), 0.0, 1.0, to_eye=[[0.6, 0.0, 0.8]])
    radiance = shade(s, (lamp,), DARK)[0]
    lambert = 0.5 / np.pi * 2.0 / 0.5**2
    assert radiance[0] == pytest.approx(lambert, rel=0.1)  # Fresnel and a rough sheen add little


def test_a_mirror_shows_a_spherical_lamp_at_its_own_radiance():
    radius, dist, intensity = 0.02, 0.5, 3.0
    lamp = PointLight((0.0, 0.0, dist), radius, (intensity,) * 3)
    s = surface((0.9, 0.9, 0.9), 1.0, MIN_ROUGHNESS)
    seen = shade(s, (lamp,), DARK)[0, 0]
    lamp_radiance = intensity / (np.pi * radius**2)
    assert 0.5 * lamp_radiance < seen < 1.5 * lamp_radiance
    off = shade(surface((0.9, 0.9, 0.9), 1.0, MIN_ROUGHNESS, to_eye=[[0.6, 0.0, 0.8]]), (lamp,), DARK)
    assert off[0, 0] < 1e-3 * seen  # the highlight is sharp


def test_visibility_scales_the_lamp_only():
    lamp = PointLight((0.0, 0.0, 0.5), 0.01, (1.0, 1.0, 1.0))
    env = Environment((0.2, 0.2, 0.2), (0.1, 0.1, 0.1))
    s = surface((0.5, 0.5, 0.5), 0.0, 0.8)
    lit = shade(s, (lamp,), env)
    shadowed = shade(s, (lamp,), env, visibility=np.zeros((1, 1), np.float32))
    ambient = shade(s, (), env)
    np.testing.assert_allclose(shadowed, ambient, rtol=1e-6)
    assert (lit > shadowed).all()


def test_parts_rebuild_the_radiance():
    lamp = PointLight((0.1, 0.2, 0.5), 0.05, (1.0, 0.9, 0.8))
    env = Environment((0.2, 0.25, 0.3), (0.05, 0.05, 0.05), (EnvLobe((0.0, 0.0, 1.0), 0.1, (2.0, 2.0, 2.0)),))
    s = surface((0.3, 0.5, 0.7), 0.0, 0.6, to_eye=[[0.0, 0.6, 0.8]])
    diffuse, specular = shade_parts(s, (lamp,), env)
    np.testing.assert_allclose(shade(s, (lamp,), env), s.rgb * diffuse + specular, rtol=1e-6)


def test_environment_blends_sky_and_ground_and_lobes():
    env = Environment((1.0, 1.0, 1.0), (0.0, 0.0, 0.0), (EnvLobe((1.0, 0.0, 0.0), 0.05, (10.0, 0.0, 0.0)),))
    dirs = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], np.float32)
    out = environment_radiance(env, dirs)
    np.testing.assert_allclose(out[0], 1.0, atol=1e-6)
    np.testing.assert_allclose(out[1], 0.0, atol=1e-6)
    assert out[2, 0] == pytest.approx(10.5, rel=1e-4)
    assert out[3, 0] == pytest.approx(0.5, abs=1e-6)
    rough = environment_radiance(env, dirs[2:3], np.float32(0.5))
    assert rough[0, 0] < out[2, 0]  # a rough reflection spreads the lobe
    irradiance = environment_irradiance(env, np.array([[0.0, 0.0, 1.0]], np.float32))
    assert irradiance[0, 1] == pytest.approx(1.0, abs=1e-6)


def test_bad_materials_name_the_field():
    with pytest.raises(ConfigError, match=r"material\.roughness"):
        Material((0.5, 0.5, 0.5), 0.0, 0.0)
    with pytest.raises(ConfigError, match=r"material\.rgb"):
        Material((1.5, 0.5, 0.5), 0.0, 0.5)
