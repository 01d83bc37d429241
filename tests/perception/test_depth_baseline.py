"""The depth-based baseline: exact on a clean depth image, blind where stereo matching fails."""

import numpy as np

from houston.core.transforms import inv_T
from houston.core.windows import stereo_windows
from houston.perception.depth_baseline import backproject, depth_needle_state
from houston.sim.arm import SimArm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.stereo_depth import stereo_depth
from houston.sim.world import SimOptions, SimWorld


def test_backprojection_inverts_projection():
    from houston.core.interfaces import CameraInfo

    K = np.array([[500.0, 0, 20], [0, 500.0, 10], [0, 0, 1]])
    info = CameraInfo(40, 20, K, np.hstack([K, np.zeros((3, 1))]), "c")
    depth = np.full((20, 40), np.nan, np.float32)
    depth[10, 30] = 0.25
    np.testing.assert_allclose(backproject(depth, info), [[10 / 500 * 0.25, 0.0, 0.25]])


def test_clean_depth_finds_the_needle_and_sgbm_depth_matches_the_scene():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(21, seed=3)
    world.teleport_arm("PSM1", world.arms["PSM1"].home + np.array([0, 0, 0, 0, 0.4, 0]))
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    T_left_world = inv_T(left.T_world_camera)
    arm = SimArm(world, "PSM1")
    T_left_tool = T_left_world @ arm.measured_cp()
    rcm = (T_left_world @ arm.T_world_base)[:3, 3]
    roi, _ = stereo_windows(left.info, right.info, T_left_tool[:3, 3], 256, 192)
    info = left.info.window(roi)
    rendered = world.render("stereo_left", roi)
    clean = np.where(rendered.needle_mask, rendered.depth_m, np.nan)
    state = depth_needle_state(clean, info, T_left_tool, rcm, world.needle.radius_m)
    assert state.found
    truth = T_left_world @ world.T_world_needle()
    assert np.linalg.norm(state.center - truth[:3, 3]) < 2e-3
    from houston.sim.pybullet_appearance import PybulletAppearance

    world.reset(21, seed=3, style=PybulletAppearance(texture_seed=4, texture_contrast=0.5))
    rendered = world.render("stereo_left", roi)
    sgbm = stereo_depth(world, roi)
    valid = np.isfinite(sgbm)
    assert valid.mean() > 0.5
    err = np.abs(sgbm[valid] - rendered.depth_m[valid])
    assert np.median(err) < 2e-3  # block matching on the textured table recovers its depth
