"""The simulated bench: holding, dropping, double grasps, misses, cable error vs cameras."""

import numpy as np
import pytest

from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, make_T
from houston.sim.arm import SimArm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.scorer import Scorer
from houston.sim.sim_control import InProcessSimControl
from houston.sim.world import SimOptions, SimWorld
from tests.conftest import grasp_with_receiver

EXACT = SimOptions(cable=CableErrorConfig().scaled(0.0))


@pytest.fixture(scope="module")
def exact_world():
    w = SimWorld(options=EXACT)
    yield w
    w.close()


@pytest.fixture(scope="module")
def cable_world():
    w = SimWorld()
    yield w
    w.close()


def test_reset_puts_the_needle_in_the_givers_jaw(cable_world):
    cable_world.reset(9, seed=4, giver="PSM2")
    expected = cable_world.T_world_tool_true("PSM2") @ T_jaw_needle(
        StartConfiguration.from_id(9), cable_world.needle, LND_JAW.grip_depth_m
    )
    np.testing.assert_allclose(cable_world.T_world_needle(), expected, atol=1e-12)
    assert Scorer(InProcessSimControl(cable_world)).holders() == ("PSM2",)


def test_released_needle_falls_onto_the_table(exact_world):
    exact_world.reset(0)
    SimArm(exact_world, "PSM1").jaw_move(LND_JAW.open_rad)
    exact_world.run_until(lambda: False, 1.5)
    scorer = Scorer(InProcessSimControl(exact_world))
    assert scorer.dropped()
    z = exact_world.needle_points_world()[:, 2]
    assert z.min() > -1e-3 and z.max() < 3e-3


def test_both_arms_can_hold_and_the_needle_follows_the_last_holder(exact_world):
    exact_world.reset(2)
    receiver = grasp_with_receiver(exact_world)
    scorer = Scorer(InProcessSimControl(exact_world))
    assert scorer.holders() == ("PSM1", "PSM2")
    held = exact_world.arms["PSM2"].held_angle
    assert exact_world.options.grasp.min_held_angle_rad <= held < exact_world.options.grasp.release_angle_rad
    assert exact_world.arms["PSM2"].jaw.q[0] == pytest.approx(held)
    giver = SimArm(exact_world, "PSM1")
    giver.jaw_move(LND_JAW.open_rad)
    giver.wait()
    assert scorer.holders() == ("PSM2",)
    T_tool_needle = inv_T(exact_world.T_world_tool_true("PSM2")) @ exact_world.T_world_needle()
    receiver.move_cp(receiver.setpoint_cp() @ make_T(p=np.array([0, 0, -0.02])))
    receiver.wait()
    np.testing.assert_allclose(
        inv_T(exact_world.T_world_tool_true("PSM2")) @ exact_world.T_world_needle(), T_tool_needle, atol=1e-9
    )


def test_jaws_closing_beside_the_wire_miss(exact_world):
    exact_world.reset(2)
    grasp_with_receiver(exact_world, lateral_offset_m=0.006)
    assert Scorer(InProcessSimControl(exact_world)).holders() == ("PSM1",)
    SimArm(exact_world, "PSM1").jaw_move(LND_JAW.open_rad)
    exact_world.run_until(lambda: False, 0.5)
    assert Scorer(InProcessSimControl(exact_world)).dropped()


def test_encoders_and_cameras_disagree_by_the_cable_error(cable_world, exact_world):
    for world, low, high in ((cable_world, 3e-4, 1e-2), (exact_world, -1, 1e-5)):
        world.reset(5, seed=11)
        arm = SimArm(world, "PSM2")
        error = np.linalg.norm(arm.measured_cp()[:3, 3] - world.T_world_tool_true("PSM2")[:3, 3])
        assert low < error < high


def test_hysteresis_shows_in_the_true_pose(cable_world):
    cable_world.reset(0, seed=1)
    arm = SimArm(cable_world, "PSM2")
    home = arm.setpoint_jp()
    poses = []
    for offset in (0.05, -0.05):
        arm.move_jp(home + offset)
        arm.wait()
        arm.move_jp(home)
        arm.wait()
        poses.append(cable_world.T_world_tool_true("PSM2")[:3, 3])
    assert np.linalg.norm(poses[0] - poses[1]) > 2e-4


def test_run_until_advances_simulated_time_by_the_span(exact_world):
    """How fast against the wall clock is `houston bench deadlines`'s to say."""
    exact_world.reset(0)
    t0 = exact_world.time_s
    exact_world.run_until(lambda: False, 2.0)
    assert exact_world.time_s - t0 == pytest.approx(2.0, abs=2 * exact_world.dt_s)


def test_jaws_stop_on_the_wire_and_the_encoder_tells_held_from_empty(exact_world):
    """Jaws closing on the 0.8 mm wire stop where their gap is its diameter (a few degrees open);
    empty jaws reach the closed angle; the encoder reports both through its offset and noise."""
    encoder = exact_world.options.jaw_encoder
    tolerance = encoder.max_offset_rad + 4 * encoder.noise_std_rad
    exact_world.reset(2)
    held = grasp_with_receiver(exact_world)
    angle = exact_world.arms["PSM2"].held_angle
    assert np.deg2rad(4.0) < angle < np.deg2rad(14.0)
    readings = []
    for _ in range(50):  # one read per physics step: within one step the encoder reads one value
        exact_world.step(1)
        readings.append(held.jaw_measured())
    assert held.jaw_measured() == readings[-1]
    assert abs(np.mean(readings) - angle) <= encoder.max_offset_rad + encoder.noise_std_rad
    assert np.std(readings) == pytest.approx(encoder.noise_std_rad, rel=0.4)
    exact_world.reset(2)
    empty = grasp_with_receiver(exact_world, lateral_offset_m=0.012)
    assert "PSM2" not in exact_world.holders
    assert empty.jaw_measured() == pytest.approx(LND_JAW.closed_rad, abs=tolerance)
    assert angle - LND_JAW.closed_rad > 4 * tolerance


def test_the_held_angle_follows_the_depth_the_wire_is_caught_at():
    rule = SimOptions().grasp
    r = 0.0004
    assert rule.held_angle_rad(0.006, r) == pytest.approx(2 * np.arctan(r / 0.006))
    assert rule.held_angle_rad(0.009, r) < rule.held_angle_rad(0.004, r)
    assert rule.held_angle_rad(1e-5, r) < rule.release_angle_rad
    assert rule.held_angle_rad(1.0, r) == rule.min_held_angle_rad
