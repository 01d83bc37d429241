"""Physical grasp test: does the wire lie between two closing jaws, and where do they stop?

Points are in the jaw (control-point) frame: x along the jaw axis (the jaws' width), y the
closing direction, z along the jaws from the hinge. A jaw of opening theta covers the wedge
|y| < z tan(theta / 2) for 0 < z < length; a wire point is caught if it lies in that wedge within
the jaws' width. A jaw closing beside the wire catches nothing. Jaws that caught the wire stop where their gap
at the caught depth equals the wire's diameter (the LND's on the 0.8 mm wire: 4.5 deg when
caught at the tips, 7.6 deg at the grip depth), short of the closed angle that empty jaws reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.tool import LND_JAW, JawSpec

__all__ = ["GraspRule", "caught_points", "grasp_offset"]


@dataclass(frozen=True)
class GraspRule:
    """Jaw geometry for the grasp test (the tool model's jaws, `houston.core.tool.LND_JAW`: their
    length and width) and the angles (rad) at which grasps form and release."""

    jaw: JawSpec = LND_JAW
    hinge_clearance_m: float = 0.0008
    contact_angle_rad: float = 0.12
    release_angle_rad: float = 0.25
    min_caught_points: int = 2
    min_held_angle_rad: float = 0.04

    def __post_init__(self) -> None:
        if not 0 < self.contact_angle_rad < self.release_angle_rad:
            raise ValueError("GraspRule: need 0 < contact_angle_rad < release_angle_rad")
        if not 0 <= self.hinge_clearance_m < self.jaw.length_m:
            raise ValueError("GraspRule: hinge_clearance_m must be within the jaw length")
        if not 0 < self.min_held_angle_rad < self.release_angle_rad:
            raise ValueError("GraspRule: need 0 < min_held_angle_rad < release_angle_rad")

    def held_angle_rad(self, depth_m: float, wire_radius_m: float) -> float:
        """The jaw angle (rad) at which jaws stop on a wire of radius `wire_radius_m` caught
        `depth_m` from the hinge: their gap there is the wire's diameter; kept between
        `min_held_angle_rad` and just under `release_angle_rad`."""
        angle = 2.0 * float(np.arctan2(wire_radius_m, max(depth_m, 1e-6)))
        return float(np.clip(angle, self.min_held_angle_rad, 0.9 * self.release_angle_rad))


def caught_points(
    points_jaw: np.ndarray, opening_rad: float, wire_radius_m: float, rule: GraspRule
) -> np.ndarray:
    """(N,) mask of wire centreline points (N, 3, jaw frame) inside the jaws' wedge."""
    x, y, z = points_jaw[:, 0], points_jaw[:, 1], points_jaw[:, 2]
    half_gap = z * np.tan(max(opening_rad, 0.0) / 2)
    in_depth = (z > rule.hinge_clearance_m) & (z < rule.jaw.length_m)
    in_width = np.abs(x) < rule.jaw.width_m / 2 + wire_radius_m
    return in_depth & in_width & (np.abs(y) < half_gap)


def grasp_offset(points_jaw: np.ndarray, caught: np.ndarray, rule: GraspRule) -> np.ndarray | None:
    """Translation (3,) in the jaw frame that the closing jaws apply to the wire, or None if
    too few points are caught: they squeeze it onto the jaws' mid-plane y = 0."""
    if int(caught.sum()) < rule.min_caught_points:
        return None
    return np.array([0.0, -float(points_jaw[caught, 1].mean()), 0.0])
