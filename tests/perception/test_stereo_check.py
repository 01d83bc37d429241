"""The rectified-pair check refuses only what it is sure of: a simulated pair passes on every
drape pattern, swapped or moved three rows it is refused, a plain pair or thin evidence passes
with a warning, and a row offset that only some corners agree on is not a refusal."""

import numpy as np
import pytest

from houston.core.errors import CalibrationError
from houston.perception.stereo_check import MIN_AGREEING, MIN_MATCHES, check_rectified_pair, pair_shift
from houston.sim.pybullet_appearance import PATTERNS, PybulletAppearance
from houston.sim.world import SimWorld


def _pair(pattern: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    world = SimWorld(SimWorld().bench.with_camera_scale(0.5))
    style = None if pattern is None else PybulletAppearance(texture_pattern=pattern, texture_seed=3)
    world.reset(9, seed=4, **({} if style is None else {"style": style}))
    left, right = world.render("stereo_left").rgb, world.render("stereo_right").rgb
    world.close()
    return left, right


@pytest.fixture(scope="module")
def pair():
    return _pair("noise")


@pytest.mark.parametrize("pattern", sorted(PATTERNS))
def test_a_rectified_pair_passes_on_every_drape_pattern(pattern):
    """Repeated texture (stripes, checks, a weave) gives corners that look alike; none of them
    makes a rectified pair look off its rows or swapped."""
    shift = check_rectified_pair(*_pair(pattern))
    assert abs(shift.dy_px) < 1 and not shift.warning.startswith("the pair")


def test_rows_within_the_tolerance_pass_and_beyond_it_are_refused(pair):
    left, right = pair
    assert abs(check_rectified_pair(left, np.roll(right, 1, axis=0)).dy_px - 1) < 0.5
    with pytest.raises(CalibrationError, match="does not look rectified"):
        check_rectified_pair(left, np.roll(right, 3, axis=0))


def test_thin_evidence_warns_and_goes_on(pair):
    """A small crop moved three rows: too few corners to be sure, so a warning, not a refusal."""
    left, right = pair
    crop = (slice(200, 236), slice(300, 364))
    shift = check_rectified_pair(left[crop], np.roll(right, 3, axis=0)[crop])
    assert shift.matches < MIN_AGREEING or shift.agreeing < MIN_AGREEING
    assert shift.warning


def test_a_rival_row_hypothesis_is_a_warning_not_a_refusal():
    """Half the scene on its rows, half three rows off: neither is sure, so it goes on, warned."""
    rng = np.random.default_rng(5)
    left = np.repeat(rng.integers(0, 255, (120, 160, 1), dtype=np.uint8), 3, axis=2)
    left = np.kron(left, np.ones((2, 2, 1), np.uint8))  # blobs a corner detector finds
    right = np.roll(left, -8, axis=1)
    right[120:] = np.roll(right, 3, axis=0)[120:]
    shift = check_rectified_pair(left, right)
    assert shift.warning and shift.on_rows >= MIN_AGREEING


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
    assert "not checked" in check_rectified_pair(black, black).warning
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
