"""The failure-mode rule (P / X / Y) on synthetic wires: pure geometry, no simulator."""

import numpy as np
import pytest

from houston.control.grasp_policy import GraspPolicyConfig
from houston.server.eval.failure_mode import classify, correction_needed_xy_m, planned_miss_m

LIMIT_M = GraspPolicyConfig().max_correction_m  # 8 mm per axis
MM = 1e-3


def wire(direction_xy, through_mm=(0.0, 0.0), half_length_mm=15.0, z_mm=0.0, n=61):
    """A straight wire (N, 3), world, m, through a point along a horizontal direction."""
    d = np.append(np.asarray(direction_xy, float), 0.0)
    d /= np.linalg.norm(d)
    s = np.linspace(-half_length_mm, half_length_mm, n)[:, None]
    return (np.array([*through_mm, z_mm]) + s * d) * MM


def arc(radius_mm=12.5, center_mm=(0.0, 0.0), n=240):
    """A flat 3/4 circle of needle wire (N, 3), world, m, tip to tail."""
    a = np.linspace(0.0, 1.5 * np.pi, n)
    return (
        np.column_stack([center_mm[0] + radius_mm * np.cos(a), center_mm[1] + radius_mm * np.sin(a), 0 * a])
        * MM
    )


ORIGIN = np.zeros(3)


def test_a_lost_needle_is_presentation():
    w = wire((0, 1), through_mm=(1.0, 0.0))
    assert classify(True, ORIGIN, ORIGIN, w, LIMIT_M).mode == "P"


def test_no_grasp_planned_or_no_close_is_presentation():
    w = wire((0, 1), through_mm=(1.0, 0.0))
    assert classify(False, None, None, w, LIMIT_M).mode == "P"
    result = classify(False, ORIGIN, None, w, LIMIT_M)
    assert result.mode == "P" and result.correction_needed_xy_m is None
    assert result.planned_miss_m == pytest.approx(1.0 * MM)


def test_a_wire_12_mm_from_the_planned_point_is_presentation_even_if_the_jaws_found_it():
    w = wire((1, 0), through_mm=(0.0, 12.0))  # runs along x, 12 mm off in y
    jaws = np.array([0.0, 12.5, 0.0]) * MM  # the correction walked the jaws onto it anyway
    result = classify(False, ORIGIN, jaws, w, LIMIT_M)
    assert result.mode == "P"
    assert result.planned_miss_m == pytest.approx(12.0 * MM)


def test_the_reach_is_per_axis_and_horizontal():
    # 7 mm along both x and y (9.9 mm away) is within an 8 mm per-axis correction
    point_wire = wire((1, 1), through_mm=(7.0, 7.0), half_length_mm=0.01, n=2)
    assert planned_miss_m(ORIGIN, point_wire) == pytest.approx(7.0 * MM, abs=1e-5)
    # a wire 10 mm below the planned point is still over it: height is no axis of the correction
    below = wire((1, 0), through_mm=(0.0, 1.0), z_mm=-10.0)
    assert planned_miss_m(ORIGIN, below) == pytest.approx(1.0 * MM)
    # the least Chebyshev distance to a slanted segment lies between its points
    slanted = np.array([[10.0, -10.0, 0.0], [-10.0, 30.0, 0.0]]) * MM  # passes x = 0 at y = 10
    assert planned_miss_m(ORIGIN, slanted) == pytest.approx(10.0 / 3.0 * MM)  # at (10/3, 10/3) mm


def test_a_correction_needed_along_x_is_x():
    w = wire((0, 1), through_mm=(3.0, 0.0))  # runs along y, 3 mm off in x
    result = classify(False, ORIGIN, ORIGIN, w, LIMIT_M)
    assert result.mode == "X"
    assert result.correction_needed_xy_m == pytest.approx((3.0 * MM, 0.0))


def test_a_correction_needed_along_y_is_y():
    w = wire((1, 0), through_mm=(0.0, -2.0))  # runs along x, 2 mm off in y
    result = classify(False, ORIGIN, ORIGIN, w, LIMIT_M)
    assert result.mode == "Y"
    assert result.correction_needed_xy_m == pytest.approx((0.0, -2.0 * MM))


def test_an_offset_along_the_wire_does_not_count():
    w = wire((1, 0))  # runs along x through the planned point
    jaws = np.array([5.0, 1.0, 0.0]) * MM  # 5 mm along the wire, 1 mm across it
    result = classify(False, ORIGIN, jaws, w, LIMIT_M)
    assert result.mode == "Y"  # comparing |dx| with |dy| of the whole offset would say X
    assert result.correction_needed_xy_m == pytest.approx((0.0, -1.0 * MM))


def test_on_a_slanted_wire_only_the_across_part_counts():
    w = wire((1, 2))
    jaws = np.array([2.0, 4.0, 0.0]) * MM + np.array([-2.0, 1.0, 0.0]) * 0.5 * MM  # along + across
    needed = correction_needed_xy_m(jaws, w)
    assert needed == pytest.approx(np.array([1.0, -0.5]) * MM)
    assert needed @ np.array([1.0, 2.0]) == pytest.approx(0.0, abs=1e-12)
    assert classify(False, ORIGIN, jaws, w, LIMIT_M).mode == "X"


def test_height_does_not_enter_the_needed_correction():
    w = wire((0, 1), through_mm=(1.0, 0.0), z_mm=-4.0)
    assert correction_needed_xy_m(ORIGIN, w) == pytest.approx((1.0 * MM, 0.0))


def test_past_the_end_of_the_wire_the_whole_offset_counts():
    w = wire((1, 0), half_length_mm=5.0)  # from x = -5 to 5 mm
    jaws = np.array([9.0, 1.0, 0.0]) * MM  # 4 mm past the end
    assert correction_needed_xy_m(jaws, w) == pytest.approx((-4.0 * MM, -1.0 * MM))
    assert classify(False, ORIGIN, jaws, w, LIMIT_M).mode == "X"


def test_on_a_needle_arc_the_direction_at_the_grasp_decides():
    needle = arc()
    # near the tip the wire runs along y: 2 mm out along x and 3 mm along the wire is X, and
    # what is needed is the way back to the circle, radially (what lies along the wire is not)
    jaws = needle[2] + [0.002, 0.003, 0.0]
    result = classify(False, needle[2], jaws, needle, LIMIT_M)
    assert result.mode == "X"
    radial = jaws[:2] / np.linalg.norm(jaws[:2])
    expected = -(np.linalg.norm(jaws[:2]) - 12.5 * MM) * radial
    assert np.array(result.correction_needed_xy_m) == pytest.approx(
        expected, abs=0.05 * MM
    )  # chords of the polyline
    k = len(needle) // 3  # at 90 degrees the wire runs along x: a radial miss is along y
    result = classify(False, needle[k], needle[k] + [0.0005, 0.002, 0.0], needle, LIMIT_M)
    assert result.mode == "Y"
    assert abs(result.correction_needed_xy_m[0]) < 0.1 * MM


def test_the_wire_must_have_two_points():
    with pytest.raises(ValueError, match="two points"):
        classify(False, ORIGIN, ORIGIN, np.zeros((1, 3)), LIMIT_M)
