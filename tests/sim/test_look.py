"""Looks: a simulator's every camera read drawn by the look's renderer, the ray caster's look
fixed by its seed while the sensor noise changes from frame to frame."""

import cv2
import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.sim.look import LAB_A, LAB_B, LABS, PYBULLET, RENDERER_NAMES, Look
from houston.sim.renderers import RENDERERS
from houston.sim.sim_camera import SimCamera
from houston.sim.stereo_depth import stereo_depth
from houston.sim.world import SimOptions, SimWorld


def test_the_renderers_are_keyed_by_the_looks_names():
    assert tuple(RENDERERS) == RENDERER_NAMES
    assert Look().is_pybullet and Look().argv() == []
    assert LAB_A.argv() == ["--renderer", "raycast", "--look", str(LAB_A.seed)]
    assert LAB_A != LAB_B and set(LABS.values()) == {LAB_A, LAB_B}
    with pytest.raises(ConfigError, match="--renderer"):
        Look("blender")
    with pytest.raises(ConfigError, match="--look"):
        Look("raycast", -1)


@pytest.fixture(scope="module")
def worlds():
    bench = SimWorld().bench.with_camera_scale(0.5)
    pair = {look: SimWorld(bench, SimOptions(look=look)) for look in (Look(PYBULLET), LAB_A)}
    for world in pair.values():
        world.reset(3, seed=1, giver="PSM1")
    yield pair
    for world in pair.values():
        world.close()


def _window(world: SimWorld) -> Roi:
    u, v = world.cameras["stereo_left"].project(world.needle_points_world())[0].mean(axis=0)
    return Roi(int(u) - 24, int(v) - 16, 48, 32)


def test_a_lab_look_draws_every_read_and_sees_the_needle_where_pybullet_does(worlds):
    pybullet, lab = worlds[Look(PYBULLET)], worlds[LAB_A]
    roi = _window(lab)
    ours = SimCamera(lab, "stereo_left").read(roi)
    theirs = SimCamera(pybullet, "stereo_left").read(roi)
    assert ours.rgb.shape == theirs.rgb.shape == (32, 48, 3)
    assert np.abs(ours.rgb.astype(int) - theirs.rgb.astype(int)).mean() > 10  # another look
    a, b = lab.render("stereo_left", roi).needle_mask, pybullet.render("stereo_left", roi).needle_mask
    near_b = cv2.dilate(b.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert a.sum() > 10 and (a & near_b).sum() > 0.9 * a.sum()


def test_the_look_stays_and_the_noise_changes_from_frame_to_frame(worlds):
    lab = worlds[LAB_A]
    roi = _window(lab)
    first = lab.render("stereo_left", roi).rgb.astype(int)
    again = lab.render("stereo_left", roi).rgb.astype(int)
    np.testing.assert_array_equal(first, again)  # the same moment: the same image
    lab.time_s += 0.033
    later = lab.render("stereo_left", roi).rgb.astype(int)
    lab.time_s -= 0.033
    assert not np.array_equal(first, later)
    assert np.abs(first - later).mean() < 6  # only the noise


def test_the_depth_camera_matches_the_looks_own_pair(worlds):
    lab, pybullet = worlds[LAB_A], worlds[Look(PYBULLET)]
    near = _window(lab)
    roi = Roi(near.u0 - 96, near.v0, 240, 32)
    ours, theirs = stereo_depth(lab, roi), stereo_depth(pybullet, roi)
    assert ours.shape == (32, 240)
    assert not np.array_equal(ours, theirs, equal_nan=True)  # matched on the lab's own images
