"""A simulator told a bench file other than its own: the arms and cameras report the told poses,
the world (what renders, what the scorer sees) stays its own."""

from importlib import resources

import numpy as np

from houston.core.bench import load_bench_config
from houston.core.bench_poses import with_poses
from houston.core.transforms import make_T
from houston.sim.arm import SimArm
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimOptions, SimWorld

SHIPPED = resources.files("houston.core").joinpath("bench.toml").read_text()


def test_the_controller_is_told_the_believed_poses_and_the_world_keeps_its_own(tmp_path):
    own = load_bench_config()
    moved_base = make_T(p=np.array([0.004, -0.003, 0.002])) @ own.arm("PSM1").T_world_base
    moved_camera = make_T(p=np.array([0.0, 0.005, 0.0])) @ own.stereo.T_world_camera
    told_file = tmp_path / "told.toml"
    told_file.write_text(with_poses(SHIPPED, {"PSM1": moved_base}, {"stereo": moved_camera}))
    told = load_bench_config(told_file)
    plain, world = SimWorld(), SimWorld(options=SimOptions(believed_bench=told))
    for w in (plain, world):
        w.reset(0)
    arm = SimArm(world, "PSM1")
    np.testing.assert_allclose(arm.T_world_base, moved_base, atol=1e-9)
    np.testing.assert_allclose(arm.setpoint_cp(), moved_base @ world.kinematics.forward(arm.setpoint_jp()))
    np.testing.assert_allclose(world.arms["PSM1"].T_world_base, own.arm("PSM1").T_world_base)  # truly
    np.testing.assert_allclose(world.T_world_tool_true("PSM1"), plain.T_world_tool_true("PSM1"), atol=1e-12)
    np.testing.assert_allclose(SimCamera(world, "stereo_left").T_world_camera, moved_camera, atol=1e-9)
    np.testing.assert_allclose(
        world.cameras["stereo_left"].T_world_camera, plain.cameras["stereo_left"].T_world_camera
    )
    assert world.believed_bench is told and plain.believed_bench is plain.bench
