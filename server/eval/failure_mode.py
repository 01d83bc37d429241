"""Failure modes of a failed handover, as the paper's Table I names them: P, X or Y.

- **P** (presentation): the needle was not presented where the grasp can reach it. The needle
  was lost (no grasp was planned, the giver no longer held it, or the receiver never closed on
  it), or the true wire lies farther from the planned grasp point (where the controller aimed
  the receiver's jaws, on the wire it perceived, before any correction) than the grasp
  correction can move the jaws: more than `max_correction_m` along world x or world y
  (`GraspPolicyConfig.max_correction_m`, a per-axis bound) to every point of the wire.
- **X** / **Y** (grasp positioning): the wire was within reach, but when the receiver closed,
  the correction still needed — the horizontal motion that brings the middle of the jaws over
  the wire — lies mostly along π_x's axis (world x: horizontal in the inclined stereo camera's
  crop) or along π_y's (world y: vertical in the overhead crop). Only the part of the offset
  across the wire counts (as the demonstrations label it, `control/demos.py`): sliding along
  the wire does not bring the jaws any closer to it. Past the end of the wire there is no wire
  to slide along, so there the whole horizontal offset counts.

Height is no axis of the correction (the descent is fixed), so neither test uses it except to
find the part of the wire the jaws are at. The rule is pure: the scorer feeds it ground truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "FAILURE_MODES",
    "FailureClassification",
    "Mode",
    "classify",
    "correction_needed_xy_m",
    "planned_miss_m",
]

Mode = Literal["P", "X", "Y"]
# What each mode means, as the paper's Table II counts them.
FAILURE_MODES: dict[str, str] = {
    "P": "presentation: the needle was not presented for a grasp",
    "X": "grasp positioning: the receiver's jaws missed the wire along x",
    "Y": "grasp positioning: the receiver's jaws missed the wire along y",
}


@dataclass(frozen=True)
class FailureClassification:
    """The mode, with what decided it: the correction still needed when the receiver closed
    (world x and y, m; None if it never closed) and the per-axis distance from the planned grasp
    point to the true wire (m; None if no grasp was planned)."""

    mode: Mode
    correction_needed_xy_m: tuple[float, float] | None
    planned_miss_m: float | None


def _segments(wire_points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    wire = np.asarray(wire_points_world, float).reshape(-1, 3)
    if len(wire) < 2:
        raise ValueError("failure_mode: the wire needs at least two points")
    return wire[:-1], wire[1:] - wire[:-1]


def planned_miss_m(p_world_planned: np.ndarray, wire_points_world: np.ndarray) -> float:
    """How far the correction would have to move the jaws, along the worse of world x and y, to
    bring the planned grasp point (world, m, (3,)) over some point of the wire (a polyline, world,
    m, (N, 3)): the least Chebyshev distance in the horizontal plane from the point to the wire."""
    a, d = _segments(wire_points_world)
    u = a[:, :2] - np.asarray(p_world_planned, float)[:2]  # segment start relative to the point
    dxy = d[:, :2]
    # max(|u_x + t d_x|, |u_y + t d_y|) is convex and piecewise linear in t: its least value on
    # [0, 1] lies at an end or where a piece changes (a component, or their sum or difference, is 0).
    with np.errstate(divide="ignore", invalid="ignore"):
        kinks = np.column_stack(
            [
                -u[:, 0] / dxy[:, 0],
                -u[:, 1] / dxy[:, 1],
                -(u[:, 0] - u[:, 1]) / (dxy[:, 0] - dxy[:, 1]),
                -(u[:, 0] + u[:, 1]) / (dxy[:, 0] + dxy[:, 1]),
            ]
        )
    t = np.column_stack(
        [np.zeros(len(u)), np.ones(len(u)), np.nan_to_num(kinks, nan=0.0, posinf=0.0, neginf=0.0)]
    )
    t = np.clip(t, 0.0, 1.0)
    g = u[:, None, :] + t[:, :, None] * dxy[:, None, :]
    return float(np.min(np.max(np.abs(g), axis=2)))


def correction_needed_xy_m(p_world_jaws: np.ndarray, wire_points_world: np.ndarray) -> np.ndarray:
    """The horizontal motion (world x, y, m, (2,)) that brings the middle of the jaws (world, m,
    (3,)) over the wire (a polyline, world, m, (N, 3), ordered along it): the offset to the
    nearest point of the wire, less its part along the wire's horizontal direction there (sliding
    along the wire changes nothing), except past either end of the wire, where all of it counts."""
    a, d = _segments(wire_points_world)
    jaws = np.asarray(p_world_jaws, float)
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-24)
    s_raw = np.einsum("ij,ij->i", jaws - a, d) / length2
    s = np.clip(s_raw, 0.0, 1.0)
    nearest = a + s[:, None] * d
    k = int(np.argmin(np.linalg.norm(nearest - jaws, axis=1)))
    offset = (nearest[k] - jaws)[:2]
    past_end = (k == 0 and s_raw[k] < 0.0) or (k == len(a) - 1 and s_raw[k] > 1.0)
    tangent = d[k, :2]
    norm = float(np.linalg.norm(tangent))
    if past_end or norm < 1e-12:  # past the wire's end, or the wire runs vertically there
        return offset
    tangent = tangent / norm
    return offset - (offset @ tangent) * tangent


def classify(
    needle_lost: bool,
    p_world_planned: np.ndarray | None,
    p_world_jaws: np.ndarray | None,
    wire_points_world: np.ndarray,
    max_correction_m: float,
) -> FailureClassification:
    """The failure mode of a failed handover (see the module's doc for the rule).

    `needle_lost`: the giver no longer held the needle when the grasp was planned (ground truth).
    `p_world_planned`: the planned grasp point (world, m, (3,)), None if no grasp was planned.
    `p_world_jaws`: the true middle of the receiver's jaws when it closed (world, m, (3,)), None
    if it never closed. `wire_points_world`: the true wire centreline (world, m, (N, 3), ordered
    from tip to tail) at that moment (or, if the receiver never closed, when the grasp was
    planned). `max_correction_m`: how far the correction may move the jaws along each axis (m).
    """
    miss = None if p_world_planned is None else planned_miss_m(p_world_planned, wire_points_world)
    needed = None if p_world_jaws is None else correction_needed_xy_m(p_world_jaws, wire_points_world)
    needed_xy = None if needed is None else (float(needed[0]), float(needed[1]))
    if needle_lost or miss is None or needed_xy is None or miss > max_correction_m:
        return FailureClassification("P", needed_xy, miss)
    mode: Mode = "X" if abs(needed_xy[0]) >= abs(needed_xy[1]) else "Y"
    return FailureClassification(mode, needed_xy, miss)
