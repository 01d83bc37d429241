"""Where the receiving jaw goes to grasp the wire of a needle of known pose."""

from __future__ import annotations

import numpy as np

from houston.core.needle_state import NeedleState
from houston.core.transforms import make_T

__all__ = ["across_wire_horizontal", "arc_point", "counter_clockwise_frame", "top_down_grasp"]


def arc_point(T_world_needle: np.ndarray, radius_m: float, angle_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """World point (3,) and unit tangent (3,) at arc angle `angle_rad` of a needle whose arc runs
    counter-clockwise about its z axis from the tip on +x."""
    R, c = T_world_needle[:3, :3], T_world_needle[:3, 3]
    p = c + R @ (radius_m * np.array([np.cos(angle_rad), np.sin(angle_rad), 0.0]))
    t = R @ np.array([-np.sin(angle_rad), np.cos(angle_rad), 0.0])
    return p, t


def top_down_grasp(point: np.ndarray, tangent: np.ndarray, grip_depth_m: float) -> np.ndarray:
    """Jaw pose T_world_tool (4, 4) holding the wire at `point` at `grip_depth_m`: jaw x along the
    wire, jaws approaching as close to straight down as the wire allows."""
    down = np.array([0.0, 0.0, -1.0])
    z = down - (down @ tangent) * tangent
    z /= np.linalg.norm(z)
    return make_T(np.column_stack([tangent, np.cross(z, tangent), z]), point - z * grip_depth_m)


def counter_clockwise_frame(state: NeedleState, T_world_needle: np.ndarray) -> np.ndarray:
    """The estimated needle frame turned so its arc runs counter-clockwise from the tip: the
    side of the tip on which most RANSAC inliers lie."""
    pts = state.cloud[state.inlier_mask] - T_world_needle[:3, 3]
    side = float(np.sum(pts @ T_world_needle[:3, 1]))
    return T_world_needle if side >= 0 else T_world_needle @ np.diag([1.0, -1.0, -1.0, 1.0])


def across_wire_horizontal(tangent: np.ndarray) -> np.ndarray:
    """The horizontal unit vector (world, (3,)) across a wire of direction `tangent` (world,
    (3,)): the wire's horizontal direction turned +90 deg about world z (world x for a wire that
    runs straight up or down)."""
    t = np.array([tangent[0], tangent[1], 0.0])
    norm = float(np.linalg.norm(t))
    if norm < 1e-9:
        return np.array([1.0, 0.0, 0.0])
    return np.array([-t[1], t[0], 0.0]) / norm
