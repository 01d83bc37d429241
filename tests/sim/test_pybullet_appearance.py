"""Scene randomisation: seeded, valid, and visible in renders."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import ConfigError
from houston.sim.pybullet_appearance import (
    PATTERNS,
    PybulletAppearance,
    random_pybullet_appearance,
    table_texture,
)
from houston.sim.world import SimWorld


def test_random_styles_are_seeded_and_valid():
    a = random_pybullet_appearance(np.random.default_rng(1))
    b = random_pybullet_appearance(np.random.default_rng(1))
    c = random_pybullet_appearance(np.random.default_rng(2))
    assert a == b and a != c
    assert table_texture(a).shape == (512, 512, 3)

    def spread(style):
        return table_texture(style).reshape(-1, 3).std(axis=0).max()

    assert spread(PybulletAppearance(texture_seed=None)) == 0
    assert spread(PybulletAppearance()) > 1  # the bench drape has a fabric grain


def test_bad_style_names_the_field():
    with pytest.raises(ConfigError, match=r"style\.ambient"):
        PybulletAppearance(ambient=-1.0)
    with pytest.raises(ConfigError, match=r"style\.distractors"):
        PybulletAppearance(distractors=-2)


def test_style_changes_the_render_but_not_the_needle_mask():
    world = SimWorld(load_bench_config().with_camera_scale(0.25))
    world.reset(0)
    plain = world.render("stereo_left")
    world.reset(
        0, style=PybulletAppearance(table_rgb=(0.2, 0.5, 0.3), texture_seed=5, distractors=5, ambient=0.9)
    )
    styled = world.render("stereo_left")
    assert len(world.distractor_ids) == 5
    assert np.mean(np.abs(plain.rgb.astype(int) - styled.rgb)) > 10
    assert np.array_equal(plain.needle_mask, styled.needle_mask)
    world.close()


@pytest.mark.parametrize("pattern", sorted(PATTERNS))
def test_every_drape_pattern_is_seeded_and_within_range(pattern):
    style = PybulletAppearance(texture_pattern=pattern, texture_seed=3)
    a, b = table_texture(style), table_texture(style)
    assert np.array_equal(a, b)
    layer = PATTERNS[pattern](64, np.random.default_rng(0))
    assert layer.shape == (64, 64) and layer.min() >= -1.0 and layer.max() <= 1.0
    if pattern != "noise":  # a pattern is laid over the grain
        assert np.abs(a.astype(int) - table_texture(PybulletAppearance(texture_seed=3))).mean() > 5


def test_an_unknown_pattern_or_a_tint_out_of_range_names_the_field():
    with pytest.raises(ConfigError, match=r"style\.texture_pattern"):
        PybulletAppearance(texture_pattern="plaid")
    with pytest.raises(ConfigError, match=r"style\.tool_tint"):
        PybulletAppearance(tool_tint=(1.0, -0.1, 1.0))


def test_a_tool_tint_recolours_the_arms_and_the_bench_style_restores_them():
    world = SimWorld(load_bench_config().with_camera_scale(0.25))
    world.reset(0)
    arm = world.arms["PSM1"]

    def colours():
        return {int(s[1]): tuple(round(c, 3) for c in s[7]) for s in world.p.getVisualShapeData(arm.uid)}

    bench = colours()
    world.reset(0, style=PybulletAppearance(tool_tint=(2.0, 1.0, 0.5)))
    tinted = colours()
    for link, rgba in arm.link_rgba.items():
        expected = np.clip(np.asarray(rgba[:3]) * (2.0, 1.0, 0.5), 0, 1)
        assert np.allclose(tinted[link][:3], expected, atol=2e-3)
    world.reset(0)
    assert colours() == bench
    world.close()
