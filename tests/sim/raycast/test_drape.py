"""Drape textures: every pattern, seeded, in range, sampled where asked."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.raycast.drape import PATTERNS, TEXEL_M, DrapeSpec, DrapeTexture

HALF_M = 0.03  # a small table keeps these tests fast


def spec(kind: str, seed: int = 1, **kw) -> DrapeSpec:
    base = dict(
        kind=kind,
        rgb=(0.1, 0.2, 0.4),
        rgb2=(0.6, 0.6, 0.6),
        scale_m=0.002,
        contrast=0.5,
        fold_height_m=0.002,
        fold_wavelength_m=0.02,
        seed=seed,
    )
    return DrapeSpec(**(base | kw))


@pytest.mark.parametrize("kind", sorted(PATTERNS))
def test_every_pattern_is_seeded_and_within_its_colours(kind):
    a = DrapeTexture(spec(kind), HALF_M, HALF_M)
    b = DrapeTexture(spec(kind), HALF_M, HALF_M)
    c = DrapeTexture(spec(kind, seed=2), HALF_M, HALF_M)
    np.testing.assert_array_equal(a.albedo, b.albedo)
    assert not np.array_equal(a.albedo, c.albedo)
    assert a.albedo.shape == (round(2 * HALF_M / TEXEL_M), round(2 * HALF_M / TEXEL_M), 3)
    lo, hi = np.minimum((0.1, 0.2, 0.4), (0.6, 0.6, 0.6)), np.maximum((0.1, 0.2, 0.4), (0.6, 0.6, 0.6))
    assert (a.albedo >= lo - 1e-6).all() and (a.albedo <= hi + 1e-6).all()
    assert a.albedo.reshape(-1, 3).std(axis=0).max() > 0.005  # a pattern, not a plain colour


def test_sampling_reads_the_texel_under_a_table_point():
    tex = DrapeTexture(spec("mottled"), HALF_M, HALF_M)
    row, col = 37, 91
    xy = np.array([[col * TEXEL_M - HALF_M, row * TEXEL_M - HALF_M]])
    np.testing.assert_allclose(tex.albedo_at(xy)[0], tex.albedo[row, col], atol=1e-6)
    many = np.random.default_rng(0).uniform(-HALF_M, HALF_M, (40_000, 2))  # more than OpenCV's map rows
    assert tex.albedo_at(many).shape == (40_000, 3)


def test_folds_tilt_the_normal_and_a_flat_drape_does_not():
    xy = np.random.default_rng(1).uniform(-HALF_M, HALF_M, (500, 2))
    folded = DrapeTexture(spec("paper"), HALF_M, HALF_M).normal_at(xy)
    flat = DrapeTexture(spec("paper", fold_height_m=0.0), HALF_M, HALF_M).normal_at(xy)
    np.testing.assert_allclose(np.linalg.norm(folded, axis=1), 1.0, atol=1e-5)
    assert (folded[:, 2] > 0.5).all() and folded[:, 2].min() < 0.9999
    np.testing.assert_allclose(flat, np.tile([0.0, 0.0, 1.0], (500, 1)), atol=1e-6)


def test_a_bad_drape_names_the_field():
    with pytest.raises(ConfigError, match=r"drape\.kind"):
        spec("velvet")
    with pytest.raises(ConfigError, match=r"drape\.contrast"):
        spec("woven", contrast=2.0)
