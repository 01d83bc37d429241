"""Camera effects: each does what it says and nothing when off."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.raycast.effects import (
    CameraEffects,
    Frame,
    apply_effects,
    defocus,
    jpeg,
    motion_kernel,
    sensor,
    tone,
    vignette,
)


def test_defocus_blurs_by_depth_and_not_at_the_focus():
    image = np.zeros((41, 41, 3), np.float32)
    image[20, 20] = 1.0
    at_focus = np.full((41, 41), 0.25, np.float32)
    np.testing.assert_allclose(defocus(image, at_focus, 0.25, 3.0), image, atol=1e-6)
    far = np.full((41, 41), 1.0, np.float32)  # circle of confusion 3 * (1 - 0.25) = 2.25 px
    blurred = defocus(image, far, 0.25, 3.0)
    assert blurred.sum() == pytest.approx(image.sum(), rel=1e-4)
    assert blurred[20, 20, 0] < 0.2 and blurred[20, 22, 0] > 0 and blurred[20, 25, 0] == 0


def test_motion_streak_has_the_length_and_direction_asked():
    k = motion_kernel(6.0, 0.0)
    assert k.sum() == pytest.approx(1.0)
    centre = k.shape[0] // 2
    assert k[centre].sum() == pytest.approx(1.0, abs=1e-6)  # all on the middle row
    assert np.ptp(np.flatnonzero(k[centre])) == pytest.approx(6, abs=1)
    vertical = motion_kernel(6.0, np.pi / 2)
    np.testing.assert_allclose(vertical, k.T, atol=1e-6)


def test_vignette_is_one_at_the_principal_point_and_falls_to_the_corners():
    gain = vignette((720, 1280), 0, 0, 639.5, 359.5, (1280, 720), 0.4)[..., 0]
    assert gain[359:361, 639:641].min() > 0.9999
    assert gain[0, 0] == pytest.approx(0.6, abs=1e-3)
    window = vignette((10, 10), 100, 50, 639.5, 359.5, (1280, 720), 0.4)[..., 0]
    np.testing.assert_allclose(window, gain[50:60, 100:110], atol=1e-6)  # full-image coordinates


@pytest.mark.parametrize(("u0", "v0"), [(0, 0), (1, 0), (0, 1), (1, 1)])
def test_a_bayer_sensor_keeps_a_flat_colour_in_every_phase(u0, v0):
    flat = np.zeros((16, 16, 3), np.float32) + np.array([0.8, 0.3, 0.1], np.float32)
    out = sensor(flat, CameraEffects(bayer=True), u0, v0, np.random.default_rng(0))
    np.testing.assert_allclose(out[4:12, 4:12].reshape(-1, 3).mean(axis=0), [0.8, 0.3, 0.1], atol=1e-3)


def test_sensor_noise_grows_with_the_signal():
    fx = CameraEffects(shot_noise=0.01, read_noise=0.001)
    rng = np.random.default_rng(0)
    dim = sensor(np.full((64, 64, 3), 0.05, np.float32), fx, 0, 0, rng)
    bright = sensor(np.full((64, 64, 3), 0.5, np.float32), fx, 0, 0, rng)
    assert bright.std() > 2 * dim.std() > 0
    assert bright.std() == pytest.approx(np.sqrt(0.01 * 0.5 + 0.001**2), rel=0.1)


def test_tone_is_monotonic_and_spans_the_range():
    ramp = np.linspace(0, 1, 256, dtype=np.float32)
    out = tone(ramp, 2.2, 0.3)
    assert out.dtype == np.uint8 and out[0] == 0 and out[-1] == 255
    assert (np.diff(out.astype(int)) >= 0).all()


def test_jpeg_keeps_the_picture_and_loses_detail():
    rng = np.random.default_rng(0)
    image = (rng.random((64, 64, 3)) * 255).astype(np.uint8)
    assert jpeg(image, 0) is image
    out = jpeg(image, 60)
    assert out.shape == image.shape and not np.array_equal(out, image)
    assert abs(float(out.mean()) - float(image.mean())) < 3


def test_no_effects_is_a_plain_tone_mapping():
    radiance = np.random.default_rng(0).random((32, 48, 3)).astype(np.float32)
    frame = Frame(0, 0, 24, 16, (48, 32))
    out = apply_effects(radiance, np.ones((32, 48)), CameraEffects(), frame, 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(out, tone(radiance, 2.2, 0.0))


def test_bad_effects_name_the_field():
    with pytest.raises(ConfigError, match=r"effects\.vignetting"):
        CameraEffects(vignetting=1.5)
    with pytest.raises(ConfigError, match=r"effects\.jpeg_quality"):
        CameraEffects(jpeg_quality=101)
    with pytest.raises(ConfigError, match=r"effects\.exposure"):
        CameraEffects(exposure=0.0)
