"""The calibration plate in the ray caster: its printed face carries the target where the target
frame says (a flat picture of it shows every corner where it should be), the lab look draws it
in the jaws where it truly is, and it travels in a scene snapshot to another world."""

import numpy as np
import pytest

from houston.control.calibrate import CalibrationConfig, plan_calibration_poses
from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.transforms import inv_T, make_T
from houston.perception.calib_target import detect_target
from houston.sim.cable_error import CableErrorConfig
from houston.sim.calib_plate import HeldPlate
from houston.sim.look import LAB_A
from houston.sim.raycast.plate import PlateTexture, plate_shape
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

# A plate of larger squares than the shipped one: lab A's blurred camera reads its markers.
BIG = CharucoTarget(4, 3, 0.012, 0.009)


def test_the_printed_face_carries_the_target_where_its_frame_says():
    target = CharucoTarget()
    texture = PlateTexture(HeldPlate("PSM1", target, nominal_T_tool_target(target)), np.eye(4))
    step_m, low_m = 0.0002, -0.004
    xs, ys = np.arange(low_m, 0.044, step_m), np.arange(low_m, 0.036, step_m)
    X, Y = np.meshgrid(xs, ys)
    points = np.c_[X.ravel(), Y.ravel(), np.zeros(X.size)]
    grey = (255 * texture.albedo_at(points)[:, 0] / texture.albedo.max()).reshape(X.shape).astype(np.uint8)
    seen = detect_target(target, grey)
    assert len(seen.corner_ids) == len(target.corners_target_m)
    expected_px = (target.corners_target_m[seen.corner_ids, :2] - low_m) / step_m
    assert np.abs(seen.points - expected_px).max() < 0.1
    behind = texture.albedo_at(np.array([[0.02, 0.016, 0.001]]))  # the plate's back is plain
    assert behind[0, 0] == pytest.approx(texture.albedo.max(), abs=0.01)


def test_the_plate_box_is_the_printed_face_and_its_thickness_behind():
    target = CharucoTarget()
    plate = HeldPlate("PSM1", target, nominal_T_tool_target(target))
    T = make_T(p=np.array([0.1, 0.0, 0.05]))
    box = plate_shape(plate, T)
    origin = np.array([0.1 + 0.02, 0.016, 0.0])  # in front of the printed face (-z side)
    t = box.hit(origin, np.array([[0.0, 0.0, 1.0]]))
    assert t[0] == pytest.approx(0.05)


@pytest.mark.slow
def test_the_lab_look_draws_the_plate_where_it_truly_is():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0), look=LAB_A))
    world.reset(0)
    world.holders.clear()
    world.place_needle(make_T(p=np.array([0.2, 0.2, 0.002])))
    X = nominal_T_tool_target(BIG)
    world.hold_plate("PSM1", BIG, X)
    base = world.arms["PSM1"].T_world_base
    camera = world.cameras["stereo_left"]
    centre = (inv_T(base) @ np.r_[world.bench.world.workspace_center_m, 1.0])[:3]
    plan = plan_calibration_poses(
        CalibrationConfig(poses=6),
        world.kinematics,
        BIG,
        inv_T(camera.T_world_camera) @ base,
        X,
        centre,
        world.arms["PSM1"].home,
    )
    rig = sim_rig(world)
    found = 0
    for q in plan:
        rig.arms["PSM1"].move_jp(q)
        rig.arms["PSM1"].wait()
        seen = detect_target(BIG, world.render("stereo_left").rgb)
        T = world.T_world_plate()
        truth_px, _ = camera.project(BIG.corners_target_m[seen.corner_ids] @ T[:3, :3].T + T[:3, 3])
        if len(seen.corner_ids):
            assert np.abs(seen.points - truth_px).max() < 1.5
        found += len(seen.corner_ids)
    assert found >= 6
    mirror = SimWorld()
    mirror.show(world.snapshot())
    assert mirror.plate is not None and mirror.plate.same(world.plate)
    np.testing.assert_allclose(mirror.T_world_plate(), world.T_world_plate(), atol=1e-9)
    mirror.close()
    world.close()
