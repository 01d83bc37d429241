"""The arm-to-camera registration in the simulator (the short version: one arm, 8 poses): the
plate's poses planned within the limits and facing the camera, seen at every pose, and the arm's
base in the camera recovered from a guess 5 mm and 3 deg off (cable error off: with it on, the
fit does not yet average it out, issue 29)."""

import numpy as np
import pytest

from houston.control.calibrate import CalibrationConfig, calibrate_arm, plan_calibration_poses
from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.errors import ConfigError
from houston.core.transforms import inv_T, make_T, rotation_angle, so3_exp
from houston.sim.cable_error import CableErrorConfig
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

ARM = "PSM1"
OFF = make_T(so3_exp(np.radians(3.0) * np.array([0.6, 0.6, -0.52])), np.array([3e-3, -3e-3, 2.9e-3]))


def _setup(cable_scale: float):
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(cable_scale)))
    world.reset(0)
    target = CharucoTarget()
    X = nominal_T_tool_target(target)
    world.hold_plate(ARM, target, X)
    base = world.arms[ARM].T_world_base
    true_Z = inv_T(world.cameras["stereo_left"].T_world_camera) @ base
    bench_Z = inv_T(world.calibrated_T_world_camera["stereo_left"]) @ base
    centre = (inv_T(base) @ np.r_[world.bench.world.workspace_center_m, 1.0])[:3]
    return world, target, X, true_Z, bench_Z, centre


def test_the_plan_stays_within_the_limits_and_turns_the_plate_to_the_camera():
    world, target, X, _, bench_Z, centre = _setup(0.0)
    cfg = CalibrationConfig(poses=10, seed=3)
    plan = plan_calibration_poses(cfg, world.kinematics, target, bench_Z, X, centre, world.arms[ARM].home)
    camera_base = inv_T(bench_Z)[:3, 3]
    for q in plan:
        assert world.kinematics.within_limits(q, cfg.limit_margin_rad)
        T = world.kinematics.forward(q) @ X
        middle = T[:3, :3] @ np.array([*target.size_m, 0.0]) / 2 + T[:3, 3]
        assert np.all(np.abs(middle - centre) <= cfg.spread_m + 1e-6)
        to_camera = (camera_base - middle) / np.linalg.norm(camera_base - middle)
        facing_deg = np.degrees(np.arccos(np.clip(-T[:3, 2] @ to_camera, -1, 1)))
        assert facing_deg <= cfg.tilt_deg + 0.5  # the printed face (-z) toward the camera


@pytest.mark.slow
def test_the_registration_recovers_the_base_in_the_camera():
    world, target, X, true_Z, bench_Z, centre = _setup(0.0)
    rig = sim_rig(world)
    done = []
    run = calibrate_arm(
        rig,
        ARM,
        target,
        OFF @ bench_Z,
        X,
        centre,
        CalibrationConfig(poses=8),
        lambda k, n: done.append((k, n)),
    )
    assert done[-1] == (8, 8) and all(o is not None for o in run.observations)
    error = inv_T(true_Z) @ run.fit.T_camera_base
    assert 1e3 * np.linalg.norm(error[:3, 3]) < 1.0
    assert np.degrees(rotation_angle(np.eye(3), error[:3, :3])) < 0.2
    # The bench file's own stereo pose is off by the simulator's camera calibration error; the fit is closer.
    bench_error = inv_T(true_Z) @ bench_Z
    assert np.linalg.norm(error[:3, 3]) < np.linalg.norm(bench_error[:3, 3])


@pytest.mark.slow
def test_poses_the_arm_cannot_reach_are_refused():
    world, target, X, _, bench_Z, centre = _setup(0.0)
    far = centre + np.array([0.0, 0.0, 0.5])  # half a metre above the table: out of reach
    with pytest.raises(ConfigError, match="reaches 0 of 6"):
        plan_calibration_poses(
            CalibrationConfig(poses=6), world.kinematics, target, bench_Z, X, far, world.arms[ARM].home
        )
