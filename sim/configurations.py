"""The paper's 28 needle-in-gripper start configurations and the needle's pose in the jaw.

Configuration id = curve * 14 + grip * 7 + k with curve 0 = toward the stereo camera, 1 = away;
grip 0 = held at the end of the arc (the paper's "at the tip"), 1 = 30 deg inward along the arc;
omega = k * 30 deg, k = 0..6, the rotation about the wire's tangent at the grasp point.

Jaw (control-point) frame: x along the jaw axis, y the closing direction, z along the jaws. The
wire crosses the jaws along x at depth `grip_depth_m`. At omega = 0 the needle plane contains the
jaw x and y axes and the circle centre lies on +y (toward) or -y (away) of the grasp point; with
the bench's home pose the jaw y axis faces the stereo camera.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import inv_T, make_T, rot_x
from houston.sim.needle import NeedleSpec

__all__ = [
    "END_MARGIN_M",
    "INWARD_ANGLE_RAD",
    "N_CONFIGURATIONS",
    "OMEGA_STEP_RAD",
    "Curve",
    "Grip",
    "StartConfiguration",
    "T_jaw_needle",
    "grip_angle_rad",
]

N_CONFIGURATIONS = 28
OMEGA_STEP_RAD = np.deg2rad(30.0)
INWARD_ANGLE_RAD = np.deg2rad(30.0)
END_MARGIN_M = 0.0015
# Depth (m) along the jaws at which grasps hold the wire: the start configurations and the
# open-loop handover both use it.


class Curve(Enum):
    TOWARD = "toward"
    AWAY = "away"


class Grip(Enum):
    END = "end"
    INWARD_30 = "inward_30"


@dataclass(frozen=True)
class StartConfiguration:
    """One of the 28 start configurations."""

    config_id: int
    curve: Curve
    grip: Grip
    omega_rad: float

    @staticmethod
    def from_id(config_id: int) -> StartConfiguration:
        """The configuration with id 0..27."""
        if isinstance(config_id, bool) or not isinstance(config_id, int | np.integer):
            raise ConfigError(f"configuration id must be an integer, got {config_id!r}")
        if not 0 <= config_id < N_CONFIGURATIONS:
            raise ConfigError(f"configuration id {config_id} is unknown; expected 0..{N_CONFIGURATIONS - 1}")
        curve = Curve.TOWARD if config_id < 14 else Curve.AWAY
        grip = Grip.END if config_id % 14 < 7 else Grip.INWARD_30
        return StartConfiguration(int(config_id), curve, grip, (config_id % 7) * OMEGA_STEP_RAD)

    def label(self) -> str:
        """Short human-readable name, e.g. `toward/end/60deg`."""
        return f"{self.curve.value}/{self.grip.value}/{round(np.rad2deg(self.omega_rad))}deg"


def grip_angle_rad(config: StartConfiguration, needle: NeedleSpec) -> float:
    """Arc angle (rad, needle frame) of the grasped point."""
    end = needle.arc_rad - END_MARGIN_M / needle.radius_m
    return end - (INWARD_ANGLE_RAD if config.grip is Grip.INWARD_30 else 0.0)


def T_jaw_needle(config: StartConfiguration, needle: NeedleSpec, grip_depth_m: float) -> np.ndarray:
    """(4, 4) pose of the needle frame in the jaw frame for a start configuration."""
    phi = grip_angle_rad(config, needle)
    # A grasp frame on the needle at the grip point: x = tangent, y = toward the centre.
    p = needle.point(phi)
    t = needle.tangent(phi)
    inward = -p / np.linalg.norm(p)
    T_needle_grasp = make_T(np.column_stack([t, inward, np.cross(t, inward)]), p)
    sign = 1.0 if config.curve is Curve.TOWARD else -1.0
    R_flip = np.diag([1.0, sign, sign])
    T_jaw_grasp = make_T(rot_x(config.omega_rad) @ R_flip, np.array([0.0, 0.0, grip_depth_m]))
    return T_jaw_grasp @ inv_T(T_needle_grasp)
