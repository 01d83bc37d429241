"""The rectified-pair check: a simulated pair passes, swapped or row-shifted it is refused, a
plain pair passes unchecked."""

import numpy as np
import pytest

from houston.core.errors import CalibrationError
from houston.perception.stereo_check import MIN_RESPONSE, check_rectified_pair, pair_shift
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def pair():
    world = SimWorld(SimWorld().bench.with_camera_scale(0.5))
    world.reset(9, seed=4)
    left, right = world.render("stereo_left").rgb, world.render("stereo_right").rgb
    world.close()
    return left, right


def test_a_rectified_pair_shows_the_scene_further_left_in_the_right_image(pair):
    shift = check_rectified_pair(*pair)
    assert shift.response > MIN_RESPONSE and shift.dx_px < -10 and abs(shift.dy_px) < 1


def test_a_swapped_pair_is_refused(pair):
    left, right = pair
    with pytest.raises(CalibrationError, match="look swapped"):
        check_rectified_pair(right, left)


def test_a_pair_off_by_rows_is_refused(pair):
    left, right = pair
    with pytest.raises(CalibrationError, match="does not look rectified"):
        check_rectified_pair(left, np.roll(right, 6, axis=0))


def test_a_blank_pair_passes_unchecked_and_a_scene_at_infinity_passes():
    black = np.zeros((60, 80, 3), np.uint8)
    assert pair_shift(black, black).response < MIN_RESPONSE
    check_rectified_pair(black, black)
    far = np.random.default_rng(0).integers(0, 255, (60, 80, 3), dtype=np.uint8)
    assert check_rectified_pair(far, far).dx_px == pytest.approx(0.0, abs=0.1)
