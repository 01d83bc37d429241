"""The Depth-Based observer: stereo depth from any camera pair, the depth baseline, world frame."""

import numpy as np
import pytest

from houston.control.depth_observer import DepthNeedleObserver
from houston.core.transforms import inv_T
from houston.core.windows import stereo_windows
from houston.perception.depth_baseline import depth_needle_state
from houston.sim.arm import SimArm
from houston.sim.sim_camera import SimCamera
from houston.sim.stereo_depth import StereoDepthCamera, stereo_depth
from houston.sim.world import SimWorld


@pytest.mark.slow
def test_depth_through_the_camera_interface_equals_the_simulated_stereo_depth():
    world = SimWorld()
    world.reset(5, seed=2)
    left, right = SimCamera(world, "stereo_left"), SimCamera(world, "stereo_right")
    arm = SimArm(world, next(iter(world.holders)))
    T_left_tool = inv_T(left.T_world_camera) @ arm.measured_cp()
    roi, _ = stereo_windows(left.info, right.info, T_left_tool[:3, 3], 256, 192)
    depth_camera = StereoDepthCamera(left, right)
    image = depth_camera.read_depth(roi)
    assert image.roi == roi and image.frame_id == left.info.frame_id
    np.testing.assert_allclose(image.depth_m, stereo_depth(world, roi), rtol=1e-6, equal_nan=True)

    observer = DepthNeedleObserver(left, right, depth_camera, world.needle.radius_m)
    state = observer.observe(arm)
    rcm = (inv_T(left.T_world_camera) @ arm.T_world_base)[:3, 3]
    direct = depth_needle_state(
        stereo_depth(world, roi), left.info.window(roi), T_left_tool, rcm, world.needle.radius_m
    )
    assert state.frame_id == "world"
    if state.found and direct.found:  # encoder noise differs between reads: same answer to a few mm
        centre = (left.T_world_camera @ np.append(direct.center, 1))[:3]
        assert np.linalg.norm(state.center - centre) < 0.005
    world.close()
