"""Active presentation in the simulator: acquisition, servo toward the camera, positioning."""

from types import SimpleNamespace

import numpy as np
import pytest

from houston.control.grasp_geometry import arc_point
from houston.control.methods import rgb_observer
from houston.control.needle_observer import needle_frame
from houston.control.presentation import (
    PresentationConfig,
    acquire,
    facing_target,
    flat_pose_ik,
    handover_targets,
    position_for_handover,
    present_to_camera,
)
from houston.core.bench import load_bench_config
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.sim.arm import SimArm
from houston.sim.calibration_error import CameraCalibrationError
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.needle import needle_by_id
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

FLAT_DEG = 15.0  # how flat positioning lays the needle (deg from the table's plane)


@pytest.fixture(scope="module")
def rig():
    # Cameras where their calibration says: the servo aims c_n at the camera the controller is
    # told of, and these tests measure the result against the true camera.
    world = SimWorld(options=SimOptions(camera_calibration=CameraCalibrationError(0.0, 0.0, 0.0)))
    yield world, rgb_observer(sim_rig(world), world.needle.radius_m)
    world.close()


def angle_to_camera(world):
    T = world.T_world_needle()
    camera = world.cameras["stereo_left"].T_world_camera[:3, 3]
    v = camera - T[:3, 3]
    return np.rad2deg(np.arccos(abs(T[:3, 2] @ v) / np.linalg.norm(v)))


@pytest.mark.parametrize("toward", [(1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.6, 0.8, 0.3)])
def test_handover_targets_point_the_tip_at_the_receiver_face_up_and_down(toward):
    centre = np.array([0.01, -0.02, 0.05])
    d = np.array([toward[0], toward[1], 0.0]) / np.hypot(toward[0], toward[1])
    grasp = np.deg2rad(35.0)
    up, down = handover_targets(centre, np.array(toward), grasp)
    for T, z in ((up, 1.0), (down, -1.0)):
        R = T[:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(T[:3, 3], centre)
        np.testing.assert_allclose(R[:, 2], [0.0, 0.0, z], atol=1e-12)
        tip, _ = arc_point(T, 0.0125, 0.0)
        grasp_point, tangent = arc_point(T, 0.0125, grasp)
        chord = (tip - grasp_point) / np.linalg.norm(tip - grasp_point)
        np.testing.assert_allclose(chord, d, atol=1e-12)  # grasp point to tip: toward the receiver
        # At the grasp the wire runs half the grasp angle off d: across it is mostly across d.
        assert abs(tangent @ d) == pytest.approx(np.cos(grasp / 2))
        assert facing_target((up, down), T) is T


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


@pytest.mark.slow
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
        giver,
        receiver,
        observer,
        world.kinematics,
        centre,
        cfg,
        np.deg2rad(35.0),
        lambda *e: events.append(e),
    )
    T = world.T_world_needle()
    # The needle plane parallel to the table, to within the giver's own orientation error (the
    # cable error: 6.9 deg at the 90th percentile) and the estimate's normal: over configurations
    # 5 and 20 at seeds 0-5, median 5 deg, largest 12 deg.
    assert np.rad2deg(np.arccos(abs(T[2, 2]))) < FLAT_DEG
    assert np.all(np.abs(T[:3, 3] - centre) < np.array(cfg.box_size_m) / 2 + 0.02)
    tip, _ = arc_point(T, world.needle.radius_m, 0.0)
    grasp_point, _ = arc_point(T, world.needle.radius_m, np.deg2rad(35.0))
    chord = (tip - grasp_point)[:2] / np.linalg.norm((tip - grasp_point)[:2])
    assert chord[0] > np.cos(np.deg2rad(20.0))  # the tip points at the receiver (+x)
    assert {e[0] for e in events} == {"acquire", "position"}


@pytest.mark.slow
@pytest.mark.parametrize("config_id", [0, 17, 23, 25])
@pytest.mark.parametrize("giver", ["PSM1", "PSM2"])
def test_flat_pose_ik_keeps_the_tool_in_its_box_and_above_the_table(config_id, giver):
    bench = load_bench_config()
    mount = {m.name: m for m in bench.arms}[giver]
    arm = SimpleNamespace(T_world_base=mount.T_world_base, setpoint_jp=lambda: np.array(mount.home_jp))
    T_tool_needle = T_jaw_needle(StartConfiguration.from_id(config_id), needle_by_id(1), LND_JAW.grip_depth_m)
    toward = np.array([1.0, 0.0, 0.0]) if giver == "PSM1" else np.array([-1.0, 0.0, 0.0])
    cfg = PresentationConfig()
    targets = handover_targets(np.array(bench.world.workspace_center_m), toward, np.deg2rad(35.0))
    kinematics = PsmKinematics()
    res, target = flat_pose_ik(kinematics, arm, targets, T_tool_needle, cfg.box_size_m, cfg.min_tool_height_m)
    assert any(target is t for t in targets)
    tool = (mount.T_world_base @ kinematics.forward(res.q))[:3, 3]
    wanted = (target @ np.linalg.inv(T_tool_needle))[:3, 3]
    half = np.array(cfg.box_size_m) / 2
    assert tool[2] >= cfg.min_tool_height_m - 1e-4
    assert np.all(np.abs(tool[:2] - wanted[:2]) <= half[:2] + 1e-4)
    box_centre_z = max(wanted[2], cfg.min_tool_height_m + half[2])  # raised off the table
    assert abs(tool[2] - box_centre_z) <= half[2] + 1e-4


class _BlindOnce:
    """An observer that sees nothing the first time it is asked, then what `observer` sees."""

    def __init__(self, observer):
        self.observer, self.radius_m, self.blind = observer, observer.radius_m, True

    def observe(self, holder):
        from houston.core.needle_state import NeedleState

        if self.blind:
            self.blind = False
            return NeedleState(found=False, reason="blinded")
        return self.observer.observe(holder)


@pytest.mark.slow
def test_positioning_goes_on_from_the_last_view_carried_by_the_encoders_when_the_needle_is_not_seen(rig):
    from houston.control.needle_track import TrackingObserver

    world, observer = rig
    world.reset(5, seed=5)
    giver, receiver = SimArm(world, "PSM1"), SimArm(world, "PSM2")
    cfg = PresentationConfig()
    tracker = TrackingObserver(observer)
    assert acquire(giver, world.arms["PSM1"].home, tracker, cfg).found
    centre = np.array(world.bench.world.workspace_center_m)
    args = (giver, receiver, _BlindOnce(tracker), world.kinematics, centre, cfg, np.deg2rad(35.0))
    refused = position_for_handover(*args)
    assert not refused.steps and refused.reason == "needle not seen before positioning"
    args = (giver, receiver, _BlindOnce(tracker), world.kinematics, centre, cfg, np.deg2rad(35.0))
    result = position_for_handover(*args, carried=tracker.carried)
    assert result.steps and result.reason != "needle not seen before positioning"
    T = world.T_world_needle()
    assert np.rad2deg(np.arccos(abs(T[2, 2]))) < FLAT_DEG  # laid flat from the carried view
    assert np.all(np.abs(T[:3, 3] - centre) < np.array(cfg.box_size_m) / 2 + 0.02)
