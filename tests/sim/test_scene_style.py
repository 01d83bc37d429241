"""Scene randomisation: seeded, valid, and visible in renders."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import ConfigError
from houston.sim.scene_style import SceneStyle, random_style, table_texture
from houston.sim.world import SimWorld


def test_random_styles_are_seeded_and_valid():
    a = random_style(np.random.default_rng(1))
    b = random_style(np.random.default_rng(1))
    c = random_style(np.random.default_rng(2))
    assert a == b and a != c
    assert table_texture(a).shape == (512, 512, 3)

    def spread(style):
        return table_texture(style).reshape(-1, 3).std(axis=0).max()

    assert spread(SceneStyle(texture_seed=None)) == 0
    assert spread(SceneStyle()) > 1  # the bench drape has a fabric grain


def test_bad_style_names_the_field():
    with pytest.raises(ConfigError, match=r"style\.ambient"):
        SceneStyle(ambient=-1.0)
    with pytest.raises(ConfigError, match=r"style\.distractors"):
        SceneStyle(distractors=-2)


def test_style_changes_the_render_but_not_the_needle_mask():
    world = SimWorld(load_bench_config().with_camera_scale(0.25))
    world.reset(0)
    plain = world.render("stereo_left")
    world.reset(0, style=SceneStyle(table_rgb=(0.2, 0.5, 0.3), texture_seed=5, distractors=5, ambient=0.9))
    styled = world.render("stereo_left")
    assert len(world.distractor_ids) == 5
    assert np.mean(np.abs(plain.rgb.astype(int) - styled.rgb)) > 10
    assert np.array_equal(plain.needle_mask, styled.needle_mask)
    world.close()
