"""The grasp check's decision from the jaw angle and a needle estimate, on held and missed scenes."""

import numpy as np
import pytest

from houston.control.grasp_check import GraspCheckConfig, check_grasp, wire_distance_m
from houston.core.errors import ConfigError
from houston.core.needle_state import NeedleState
from houston.core.tool import LND_JAW

RADIUS = 0.012
# Jaws pointing straight down with their hinge 6 mm above the origin.
T_TOOL = np.array([[1.0, 0, 0, 0], [0, -1.0, 0, 0], [0, 0, -1.0, 0.006], [0, 0, 0, 1.0]])


def _needle_through(point):
    """A needle whose circle (in the x-z plane) passes through `point`."""
    center = np.asarray(point, float) + np.array([RADIUS, 0.0, 0.0])
    return NeedleState(found=True, center=center, normal=np.array([0.0, 1.0, 0.0]), inliers=40)


NOT_FOUND = NeedleState(found=False, reason="no needle pixels")


def test_wire_distance_is_measured_along_the_jaws():
    at_grip = _needle_through([0.0, 0.0, 0.0])
    assert wire_distance_m(at_grip, T_TOOL, RADIUS) == pytest.approx(0.0, abs=2e-4)
    beside = _needle_through([0.0, 0.005, 0.0])
    assert wire_distance_m(beside, T_TOOL, RADIUS) == pytest.approx(0.005, abs=2e-4)
    assert wire_distance_m(NOT_FOUND, T_TOOL, RADIUS) is None


@pytest.mark.parametrize(
    ("jaw_deg", "state", "held"),
    [
        (7.6, _needle_through([0.0, 0.0, 0.0]), True),  # stopped on the wire, seen there
        (7.6, NOT_FOUND, True),  # stopped on the wire, the view shows nothing: the jaw decides
        (4.5, _needle_through([0.0, 0.003, 0.0]), True),  # caught at the tips, seen 3 mm off
        (-20.0, _needle_through([0.0, 0.0, 0.0]), False),  # closed empty beside the wire
        (-18.5, NOT_FOUND, False),
        (7.6, _needle_through([0.0, 0.03, 0.0]), False),  # stopped on something, needle 3 cm away
        (float("nan"), NOT_FOUND, False),
    ],
)
def test_the_check_holds_only_jaws_stopped_on_the_wire_where_perception_sees_it(jaw_deg, state, held):
    check = check_grasp(np.deg2rad(jaw_deg), state, T_TOOL, RADIUS, GraspCheckConfig())
    assert check.held is held and check.reason


def test_the_jaw_threshold_lies_between_empty_and_held_jaws_with_room_for_the_encoder():
    from houston.sim.grasp import GraspRule
    from houston.sim.jaw_encoder import JawEncoderConfig

    threshold = GraspCheckConfig().min_held_angle_rad
    encoder = JawEncoderConfig()
    margin = encoder.max_offset_rad + 5 * encoder.noise_std_rad
    tips = GraspRule().held_angle_rad(LND_JAW.length_m, 0.0004)
    assert LND_JAW.closed_rad + margin < threshold < tips - margin


def test_the_check_config_is_validated():
    with pytest.raises(ConfigError, match="min_held_angle_rad"):
        GraspCheckConfig(min_held_angle_rad=-1.0)
    with pytest.raises(ConfigError, match="hold_distance_m"):
        GraspCheckConfig(hold_distance_m=0.0)
