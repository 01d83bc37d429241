"""Domain randomisation: appearances are seeded, stay within their ranges, and bad ranges are refused."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.raycast.appearance import BENCH_APPEARANCE, RaycastConfig, kelvin_rgb, sample_appearance

CENTRE = np.array([0.0, 0.0, 0.045])


def test_a_look_is_a_function_of_its_seed():
    cfg = RaycastConfig()
    assert sample_appearance(cfg, 3, CENTRE) == sample_appearance(cfg, 3, CENTRE)
    assert sample_appearance(cfg, 3, CENTRE) != sample_appearance(cfg, 4, CENTRE)


def test_looks_stay_within_the_ranges():
    cfg = RaycastConfig()
    kinds, lamp_counts, jpeg = set(), set(), []
    for seed in range(60):
        appearance = sample_appearance(cfg, seed, CENTRE)
        kinds.add(appearance.drape.kind)
        lamp_counts.add(len(appearance.lamps))
        for lamp in appearance.lamps:
            distance = np.linalg.norm(np.asarray(lamp.position_m) - CENTRE)
            assert cfg.lamp_distance_m[0] - 1e-9 <= distance <= cfg.lamp_distance_m[1] + 1e-9
            assert lamp.position_m[2] > CENTRE[2]  # above the workspace
        assert cfg.needle_roughness[0] <= appearance.needle.roughness <= cfg.needle_roughness[1]
        assert appearance.needle.metallic == 1.0
        assert cfg.clutter[0] <= len(appearance.clutter) <= cfg.clutter[1]
        fx = appearance.effects
        assert cfg.motion_px[0] <= fx.motion_px <= cfg.motion_px[1] and fx.exposure > 0
        jpeg.append(fx.jpeg_quality)
    assert kinds == set(cfg.drape_kinds)
    assert lamp_counts == set(range(cfg.lamps[0], cfg.lamps[1] + 1))
    assert 0 in jpeg and any(q >= cfg.jpeg_quality[0] for q in jpeg)


def test_the_bench_look_is_a_grey_drape_without_clutter():
    for seed in range(10):
        appearance = sample_appearance(BENCH_APPEARANCE, seed, CENTRE)
        assert appearance.clutter == ()
        rgb = np.asarray(appearance.drape.rgb)
        assert np.ptp(rgb) < 0.06 and 0.2 < rgb.mean() < 0.4


def test_colour_temperature():
    warm, daylight, cold = kelvin_rgb(2800), kelvin_rgb(6600), kelvin_rgb(9000)
    assert warm[0] == 1.0 and warm[2] < 0.5
    assert min(daylight) > 0.95
    assert cold[2] == 1.0 and cold[0] < 1.0


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("lamp_distance_m", (1.0, 0.5)),
        ("vignetting", (0.0, 1.5)),
        ("needle_roughness", (0.0, 0.2)),
        ("jpeg_quality", (0, 90)),
        ("bayer_probability", 1.5),
        ("drape_kinds", ("velvet",)),
        ("lamps", (0, 2)),
    ],
)
def test_bad_ranges_name_the_field(field, value):
    with pytest.raises(ConfigError, match=rf"raycast\.{field}"):
        RaycastConfig(**{field: value})
