"""Active presentation in the simulator: acquisition, servo toward the camera, positioning."""

import numpy as np
import pytest

from houston.control.methods import rgb_observer
from houston.control.needle_observer import needle_frame
from houston.control.presentation import PresentationConfig, acquire, position_for_handover, present_to_camera
from houston.sim.arm import SimArm
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def rig():
    world = SimWorld()
    yield world, rgb_observer(sim_rig(world), world.needle.radius_m)
    world.close()


def angle_to_camera(world):
    T = world.T_world_needle()
    camera = world.cameras["stereo_left"].T_world_camera[:3, 3]
    v = camera - T[:3, 3]
    return np.rad2deg(np.arccos(abs(T[:3, 2] @ v) / np.linalg.norm(v)))


def test_observer_sees_the_needle_where_it_is(rig):
    world, observer = rig
    world.reset(0, seed=1)
    arm = SimArm(world, "PSM1")
    state = acquire(arm, world.arms["PSM1"].home, observer, PresentationConfig())
    assert state.found and state.inliers >= 20
    truth = world.T_world_needle()
    assert np.linalg.norm(state.center - truth[:3, 3]) < 3e-3
    T = needle_frame(state)
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("config_id", [5, 20])
def test_presentation_faces_the_camera_then_positioning_lays_the_needle_flat(rig, config_id):
    world, observer = rig
    world.reset(config_id, seed=config_id)
    giver, receiver = SimArm(world, "PSM1"), SimArm(world, "PSM2")
    cfg = PresentationConfig()
    events = []
    assert acquire(giver, world.arms["PSM1"].home, observer, cfg, lambda *e: events.append(e)).found
    before = angle_to_camera(world)
    result = present_to_camera(giver, observer, world.cameras["stereo_left"].T_world_camera[:3, 3], cfg)
    assert result.iterations >= 1
    assert angle_to_camera(world) < min(15.0, before)
    centre = np.array(world.bench.world.workspace_center_m)
    position_for_handover(
        giver, receiver, observer, world.kinematics, centre, cfg, lambda *e: events.append(e)
    )
    T = world.T_world_needle()
    assert np.rad2deg(np.arccos(abs(T[2, 2]))) < 10.0  # needle plane parallel to the table
    assert np.all(np.abs(T[:3, 3] - centre) < np.array(cfg.box_size_m) / 2 + 0.02)
    assert {e[0] for e in events} == {"acquire", "position"}
