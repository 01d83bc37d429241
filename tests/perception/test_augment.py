"""Camera effects on training crops: shapes and ranges kept, the mask moved only with the
geometry, each effect doing what it says."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception.augment import (
    AugmentConfig,
    augment,
    defocus,
    jpeg,
    motion_blur,
    recolour,
    resize_crop,
    sensor_noise,
    unit_rgb,
    vignette,
    zoom,
)


def _crop(size=64):
    rng = np.random.default_rng(0)
    rgb = rng.integers(60, 200, (size, size, 3), dtype=np.uint8)
    mask = np.zeros((size, size), bool)
    mask[size // 2 - 2 : size // 2 + 2, 8:-8] = True  # a 4 px wire across
    rgb[mask] = 230
    return rgb, mask


def test_augment_gives_a_unit_crop_of_the_size_asked_and_is_seeded():
    rgb, mask = _crop(96)
    a = augment(rgb, mask, 64, AugmentConfig(), np.random.default_rng(4))
    b = augment(rgb, mask, 64, AugmentConfig(), np.random.default_rng(4))
    assert a[0].shape == (64, 64, 3) and a[0].dtype == np.float32 and a[1].shape == (64, 64)
    assert 0.0 <= a[0].min() and a[0].max() <= 1.0
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_without_a_zoom_the_mask_is_the_crops_own():
    rgb, mask = _crop()
    cfg = AugmentConfig(p_scale=0.0)
    for seed in range(5):
        _, m = augment(rgb, mask, 64, cfg, np.random.default_rng(seed))
        assert np.array_equal(m, mask)


def test_a_zoom_moves_the_mask_with_the_image():
    rgb, mask = _crop(128)
    img, m = resize_crop(unit_rgb(rgb), mask, 64)
    assert m.shape == (64, 64)
    assert m[31:33, 8:-8].all() and m.sum() == pytest.approx(mask.sum() / 4, rel=0.15)
    assert img[m].mean() > img[~m].mean() + 0.2  # the bright wire is where the mask says
    cfg = AugmentConfig(p_scale=1.0, scale=(0.5, 2.0))
    factors = [zoom(cfg, np.random.default_rng(s)) for s in range(200)]
    assert 0.5 <= min(factors) < 0.6 and 1.8 < max(factors) <= 2.0
    assert zoom(AugmentConfig(p_scale=0.0), np.random.default_rng(0)) == 1.0


def test_recolouring_keeps_grey_grey_and_stays_in_range():
    grey = np.full((8, 8, 3), 0.5, np.float32)
    colour = np.zeros((8, 8, 3), np.float32)
    colour[..., 0] = 0.8
    cfg = AugmentConfig(channel_gain=0.0, p_grey=0.0)
    for seed in range(10):
        out = recolour(np.concatenate([grey, colour]), cfg, np.random.default_rng(seed))
        assert 0.0 <= out.min() and out.max() <= 1.0
        assert np.ptp(out[:8], axis=2).max() < 1e-5  # steel stays grey under a hue rotation
    hues = {tuple(np.round(recolour(colour, cfg, np.random.default_rng(s))[0, 0], 2)) for s in range(10)}
    assert len(hues) > 5


def test_each_camera_effect_does_what_it_says():
    rgb = unit_rgb(_crop()[0])
    assert defocus(rgb, 1.5).std() < rgb.std()
    assert defocus(rgb, 0.0) is rgb
    streak = motion_blur(rgb, 6.0, 0.3)
    assert streak.mean() == pytest.approx(rgb.mean(), abs=0.01) and streak.std() < rgb.std()
    darker = vignette(np.ones((32, 48, 3), np.float32), 0.5, np.random.default_rng(0))
    assert darker.max() <= 1.0 and darker.min() >= 0.5 and darker.min() < 0.9
    noisy = sensor_noise(rgb, 0.05, np.random.default_rng(0))
    assert 0.02 < np.abs(noisy - rgb).mean() < 0.1
    smooth = defocus(rgb, 3.0)
    assert np.abs(jpeg(smooth, 95) - smooth).mean() < 0.02
    assert np.abs(jpeg(smooth, 10) - smooth).mean() > np.abs(jpeg(smooth, 95) - smooth).mean()


@pytest.mark.parametrize(
    "field, value",
    [
        ("p_noise", 1.5),
        ("scale", (2.0, 1.0)),
        ("gamma", (0.1, 1.0)),
        ("jpeg_quality", (0, 90)),
        ("hue_deg", 200.0),
    ],
)
def test_bad_ranges_name_the_field(field, value):
    with pytest.raises(ConfigError, match=rf"augment\.{field}"):
        AugmentConfig(**{field: value})
