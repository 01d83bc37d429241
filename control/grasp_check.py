"""Does the receiver hold the needle? One rule for the verification before the giver opens and
for the hold check after: two independent signals, the jaw's measured angle and stereo
perception.

- The jaw: the LND's jaws closing on the 0.8 mm wire stop a few degrees open (4.5 deg when it is
  caught at their tips, about 7.6 deg at the grip depth), while empty jaws reach the commanded
  closed angle (-20 deg); the encoder reads both within about 2 deg.
- Perception: the fitted needle circle passes through the receiver's jaws (the segment from the
  hinge to the tips, where the encoders put it), within the arm's positioning error.

The receiver holds the needle when its jaws stopped on something and perception does not see
the needle elsewhere: a view that finds no needle (held edge-on to the camera, hidden by the
tool) does not overrule the jaw, a needle seen away from the jaws does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError
from houston.core.needle_state import NeedleState
from houston.core.tool import LND_JAW
from houston.perception.ransac import circle_distances

__all__ = ["GraspCheck", "GraspCheckConfig", "check_grasp", "wire_distance_m"]


@dataclass(frozen=True)
class GraspCheckConfig:
    """The least measured jaw angle (rad) that means the jaws stopped on the wire (midway between
    the closed angle, -20 deg, and the angle at which they stop on a wire caught at their tips,
    4.5 deg), and how close (m) the fitted needle circle must pass to the receiver's jaws (the
    arm's positioning error: the encoders' jaws are up to that far from the real ones; its 90th
    percentile is 6.8 mm; docs/calibration.md)."""

    min_held_angle_rad: float = float(np.deg2rad(-8.0))
    hold_distance_m: float = 0.008

    def __post_init__(self) -> None:
        angle = self.min_held_angle_rad
        if not (np.isfinite(angle) and LND_JAW.closed_rad < angle < LND_JAW.open_rad):
            raise ConfigError(
                f"check.min_held_angle_rad: must lie between the closed and the open jaw angle"
                f" ({LND_JAW.closed_rad:.3f}..{LND_JAW.open_rad:.3f} rad), got {angle!r}"
            )
        if not (np.isfinite(self.hold_distance_m) and 0 < self.hold_distance_m <= 0.05):
            raise ConfigError(
                f"check.hold_distance_m: must be within (0, 0.05] m, got {self.hold_distance_m!r}"
            )


@dataclass(frozen=True)
class GraspCheck:
    """The verdict with what decided it: the measured jaw angle (rad), whether it means the jaws
    stopped on the wire, how far (m) the fitted circle passes from the jaws (None: perception
    found no needle), whether the receiver holds the needle, and a sentence saying why."""

    jaw_angle_rad: float
    jaws_stopped: bool
    wire_distance_m: float | None
    held: bool
    reason: str


def wire_distance_m(state: NeedleState, T_world_tool: np.ndarray, radius_m: float) -> float | None:
    """How far (m) the fitted needle circle passes from the jaws of a tool at T_world_tool (4, 4):
    the least distance over the segment from the hinge to the tips; None if no needle was found."""
    if not state.found or state.center is None or state.normal is None:
        return None
    depths = np.linspace(0.0, LND_JAW.length_m, 11)
    jaws = T_world_tool[:3, 3] + depths[:, None] * T_world_tool[:3, 2]
    return float(np.min(circle_distances(jaws, state.center, state.normal, radius_m)))


def check_grasp(
    jaw_angle_rad: float,
    state: NeedleState,
    T_world_tool: np.ndarray,
    radius_m: float,
    cfg: GraspCheckConfig,
) -> GraspCheck:
    """The verdict from the receiver's measured jaw angle (rad), a needle estimate (world) and
    the receiver's measured pose T_world_tool (4, 4), for a needle of radius `radius_m`."""
    stopped = bool(np.isfinite(jaw_angle_rad) and jaw_angle_rad >= cfg.min_held_angle_rad)
    distance = wire_distance_m(state, T_world_tool, radius_m)
    angle_deg = np.rad2deg(jaw_angle_rad)
    if not stopped:
        return GraspCheck(jaw_angle_rad, False, distance, False, f"jaws closed empty ({angle_deg:.1f} deg)")
    if distance is not None and distance >= cfg.hold_distance_m:
        return GraspCheck(
            jaw_angle_rad,
            True,
            distance,
            False,
            f"jaws stopped at {angle_deg:.1f} deg but the needle is seen {1e3 * distance:.1f} mm from them",
        )
    seen = "needle not seen" if distance is None else f"needle seen {1e3 * distance:.1f} mm from them"
    return GraspCheck(
        jaw_angle_rad, True, distance, True, f"jaws stopped on the wire at {angle_deg:.1f} deg; {seen}"
    )
