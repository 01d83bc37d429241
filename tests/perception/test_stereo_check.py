"""The rectified-pair check: a simulated pair passes, swapped or row-shifted it is refused, a
plain pair passes unchecked."""

import numpy as np
import pytest

from houston.core.errors import CalibrationError
from houston.perception.stereo_check import MIN_MATCHES, check_rectified_pair, pair_shift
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
    assert shift.matches >= MIN_MATCHES and shift.dx_px < -10 and abs(shift.dy_px) < 1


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
    assert pair_shift(black, black).matches < MIN_MATCHES
    check_rectified_pair(black, black)
    far = np.random.default_rng(0).integers(0, 255, (60, 80, 3), dtype=np.uint8)
    assert check_rectified_pair(far, far).dx_px == pytest.approx(0.0, abs=0.1)


@pytest.mark.parametrize("pattern", ["noise", "stripes", "grid"])
def test_windows_cut_around_a_near_point_are_judged_as_the_whole_pair(pattern):
    """Windows aligned on the gripper show the farther drape further right in the right window;
    relative to the windows' principal points the scene still sits further left (on stripes too,
    whose edges alone do not say which way they moved)."""
    from houston.core.transforms import inv_T
    from houston.core.windows import stereo_windows
    from houston.sim.arm import sim_arm
    from houston.sim.pybullet_appearance import PybulletAppearance

    world = SimWorld()
    world.reset(
        9,
        seed=4,
        style=PybulletAppearance(texture_pattern=pattern, texture_seed=2, table_rgb=(0.2, 0.4, 0.6)),
    )
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    tool = (inv_T(left.T_world_camera) @ sim_arm(world, "PSM1").measured_cp())[:3, 3]
    roi_l, roi_r = stereo_windows(left.info, right.info, tool, 256, 192)
    rgb_l = world.render_model(left, roi_l).rgb
    rgb_r = world.render_model(right, roi_r).rgb
    world.close()
    offset = right.info.window(roi_r).P[0, 2] - left.info.window(roi_l).P[0, 2]
    assert offset > 10  # the windows are cut a gripper's disparity apart
    shift = check_rectified_pair(rgb_l, rgb_r, offset)
    assert shift.dx_px < 0 and pair_shift(rgb_l, rgb_r).dx_px > shift.dx_px
