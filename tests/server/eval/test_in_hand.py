"""The in-hand pose measure: the start configurations are themselves, a needle turned, slid or
tilted in the jaws is measured as such, and a grasp in the simulator is measured where it was
made (constructed chains of grasps)."""

import numpy as np
import pytest

from houston.core.tool import LND_JAW
from houston.core.transforms import make_T, rot_x
from houston.server.eval.in_hand import in_hand_from_truth, in_hand_pose, start_poses
from houston.sim.arm import SimArm
from houston.sim.configurations import N_CONFIGURATIONS, StartConfiguration, grip_angle_rad
from houston.sim.needle import needle_by_id
from houston.sim.world import SimWorld
from tests.conftest import grasp_with_receiver

NEEDLE = needle_by_id(1)
GRIP = np.array([0.0, 0.0, LND_JAW.grip_depth_m])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def about_grip(R):
    """A rotation of the needle in the jaws about the grip point (4, 4, jaw frame)."""
    return make_T(R, GRIP - R @ GRIP)


@pytest.mark.parametrize("config_id", range(N_CONFIGURATIONS))
def test_each_start_configuration_is_measured_as_itself(config_id):
    pose = in_hand_pose(start_poses(NEEDLE)[config_id], NEEDLE)
    phi = grip_angle_rad(StartConfiguration.from_id(config_id), NEEDLE)
    assert pose.off_start_deg == pytest.approx(0.0, abs=0.05)
    mine, found = StartConfiguration.from_id(config_id), StartConfiguration.from_id(pose.config_id)
    # Toward at 180 deg and away at 0 deg (and the reverse) are one hold: the same wire frame in
    # the jaws, the centre on the same side.
    same_hold = found.grip is mine.grip and found.curve is not mine.curve
    assert pose.config_id == config_id or (
        same_hold and found.omega_rad + mine.omega_rad == pytest.approx(np.pi)
    )
    assert pose.arc_mm == pytest.approx(1e3 * phi * NEEDLE.radius_m, abs=0.02)
    assert pose.depth_mm == pytest.approx(1e3 * LND_JAW.grip_depth_m, abs=0.01)
    assert pose.tilt_deg < 0.1 and abs(pose.off_start_arc_mm) < 0.02


def test_a_needle_tilted_about_the_closing_axis_is_tilted_by_that_much():
    start = start_poses(NEEDLE)[3]
    pose = in_hand_pose(about_grip(rot_y(np.deg2rad(25))) @ start, NEEDLE)
    assert pose.tilt_deg == pytest.approx(25.0, abs=0.2)
    assert pose.off_start_deg == pytest.approx(25.0, abs=0.2) and pose.config_id == 3


def test_a_needle_turned_about_the_wire_is_nearest_the_configuration_it_was_turned_toward():
    start = start_poses(NEEDLE)[2]  # toward, end, omega 60 deg
    pose = in_hand_pose(about_grip(rot_x(np.deg2rad(20))) @ start, NEEDLE)
    assert pose.tilt_deg < 0.1  # the wire still lies across the jaws
    assert pose.config_id in (1, 3) and pose.off_start_deg == pytest.approx(10.0, abs=0.2)


def test_a_needle_slid_along_the_arc_is_offset_by_the_arc_length():
    start = start_poses(NEEDLE)[9]
    slide = 0.002 / NEEDLE.radius_m  # 2 mm of arc, the needle turned about its own centre
    T_needle_turned = make_T(
        np.array([[np.cos(slide), -np.sin(slide), 0], [np.sin(slide), np.cos(slide), 0], [0, 0, 1]])
    )
    pose = in_hand_pose(start @ T_needle_turned, NEEDLE)
    assert pose.off_start_arc_mm == pytest.approx(-2.0, abs=0.03)
    assert pose.depth_mm == pytest.approx(1e3 * LND_JAW.grip_depth_m, abs=0.01)


@pytest.fixture(scope="module")
def exact_world():
    from houston.sim.cable_error import CableErrorConfig
    from houston.sim.world import SimOptions

    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    yield world
    world.close()


def _hand_over(world, giver, receiver, arc_rad):
    """The receiver grasps the true wire from above at arc angle `arc_rad`, the giver lets go."""
    grasp_with_receiver(world, receiver=receiver, arc_rad=arc_rad)
    SimArm(world, giver).jaw_move(LND_JAW.open_rad)
    SimArm(world, giver).wait()
    assert tuple(world.holders) == (receiver,)
    return in_hand_from_truth(world.T_world_tool_true(receiver), world.T_world_needle(), world.needle)


@pytest.mark.parametrize("arc_deg", [30, 45])
def test_a_grasp_in_the_simulator_is_measured_where_it_held(exact_world, arc_deg):
    """The receiver grasps the true wire from above at a chosen arc angle and the giver lets go:
    the hold is measured there, square across the jaws, and the same from the world's own hold
    as from the true poses."""
    exact_world.reset(2, giver="PSM1")
    pose = _hand_over(exact_world, "PSM1", "PSM2", np.deg2rad(arc_deg))
    assert pose.to_json() == in_hand_pose(exact_world.holders["PSM2"], exact_world.needle).to_json()
    assert pose.arc_mm == pytest.approx(1e3 * np.deg2rad(arc_deg) * NEEDLE.radius_m, abs=0.6)
    assert pose.tilt_deg < 5.0
    assert abs(pose.depth_mm - 1e3 * LND_JAW.grip_depth_m) < 1.5
    assert pose.off_start_arc_mm < -3.0  # far from the end the single handovers' needles are held at


def test_the_same_hold_with_the_jaws_swapped_is_the_same_configuration():
    swapped = make_T(np.diag([-1.0, -1.0, 1.0])) @ start_poses(NEEDLE)[16]
    pose = in_hand_pose(swapped, NEEDLE)
    assert pose.config_id == 16 and pose.off_start_deg == pytest.approx(0.0, abs=0.05)
