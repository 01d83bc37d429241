"""The physical grasp test."""

import numpy as np

from houston.sim.grasp import GraspRule, caught_points, grasp_offset

RULE = GraspRule()
OPEN = np.deg2rad(60)
R_WIRE = 0.0004


def wire(y, z):
    """A straight wire along the jaw x axis at (y, z)."""
    x = np.linspace(-0.01, 0.01, 161)
    return np.column_stack([x, np.full_like(x, y), np.full_like(x, z)])


def test_wire_across_the_open_jaws_is_caught_and_centred():
    pts = wire(0.002, 0.006)
    caught = caught_points(pts, OPEN, R_WIRE, RULE)
    assert caught.sum() > 5
    np.testing.assert_allclose(grasp_offset(pts, caught, RULE), [0, -0.002, 0])


def test_wire_beside_the_jaws_is_missed():
    beside = 0.006 * np.tan(OPEN / 2) + 0.0005
    assert (
        grasp_offset(wire(beside, 0.006), caught_points(wire(beside, 0.006), OPEN, R_WIRE, RULE), RULE)
        is None
    )


def test_wire_beyond_the_tips_or_at_the_hinge_is_missed():
    for z in (RULE.jaw.length_m + 0.001, RULE.hinge_clearance_m / 2):
        assert caught_points(wire(0.0, z), OPEN, R_WIRE, RULE).sum() == 0


def test_a_narrower_opening_catches_less():
    pts = wire(0.0025, 0.005)
    assert caught_points(pts, OPEN, R_WIRE, RULE).any()
    assert not caught_points(pts, np.deg2rad(20), R_WIRE, RULE).any()


def test_wire_parallel_to_the_jaws_outside_their_width_is_missed():
    z = np.linspace(0.001, 0.009, 50)
    pts = np.column_stack([np.full_like(z, 0.003), np.zeros_like(z), z])
    assert not caught_points(pts, OPEN, R_WIRE, RULE).any()
