"""The PSM with Large Needle Driver 400006 as a modified-DH table (numbers from the dVRK's PSM.json).

Modified (Craig) DH: link i is `RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`, and joint i adds
its value to `theta` (revolute) or `d` (prismatic). Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


class JointType(Enum):
    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


@dataclass(frozen=True)
class DhJoint:
    """One modified-DH row with its joint limits (rad or m) and velocity limit (rad/s or m/s)."""

    name: str
    joint_type: JointType
    alpha_rad: float
    a_m: float
    d_m: float
    theta_rad: float
    lower: float
    upper: float
    velocity_limit: float

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"{self.name}: lower limit {self.lower} must be below upper {self.upper}")
        if self.velocity_limit <= 0:
            raise ValueError(f"{self.name}: velocity_limit must be positive")


HALF_PI = np.pi / 2

# Velocity limits are the dVRK's default trajectory limits for the PSM (rad/s, m/s).
PSM_LND_DH: tuple[DhJoint, ...] = (
    DhJoint("outer_yaw", JointType.REVOLUTE, HALF_PI, 0.0, 0.0, HALF_PI, -1.588, 1.588, 1.0),
    DhJoint("outer_pitch", JointType.REVOLUTE, -HALF_PI, 0.0, 0.0, -HALF_PI, -0.925, 0.925, 1.0),
    DhJoint("outer_insertion", JointType.PRISMATIC, HALF_PI, 0.0, -0.4318, 0.0, 0.0, 0.24, 0.1),
    DhJoint("outer_roll", JointType.REVOLUTE, 0.0, 0.0, 0.4162, 0.0, -4.538, 4.538, 3.0),
    DhJoint("outer_wrist_pitch", JointType.REVOLUTE, -HALF_PI, 0.0, 0.0, -HALF_PI, -1.396, 1.396, 3.0),
    DhJoint("outer_wrist_yaw", JointType.REVOLUTE, -HALF_PI, 0.0091, 0.0, -HALF_PI, -1.396, 1.396, 3.0),
)

# Rotation from the last DH frame to the dVRK control point (on the wrist-yaw axis).
# In the control-point frame: z runs along the jaws, x along the jaw (and wrist-yaw) axis,
# y is the direction in which the jaws open and close.
TOOLTIP_R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class JawSpec:
    """The Large Needle Driver's jaws: angle limits (rad), length and width (m), speed (rad/s), and
    the grip depth (m along the jaws from the control point) where a grasp holds the wire: the
    start configurations put it there, the handover aims it there and the grasp policies' crops
    centre on it."""

    lower_rad: float = -0.698
    upper_rad: float = 1.396
    open_rad: float = np.deg2rad(60.0)
    closed_rad: float = np.deg2rad(-20.0)
    length_m: float = 0.0102
    width_m: float = 0.0025
    grip_depth_m: float = 0.006
    velocity_limit: float = 2.0


LND_JAW = JawSpec()
