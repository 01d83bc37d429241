"""The PSM with Large Needle Driver 400006 as a modified-DH table (numbers from the dVRK's PSM.json).

Modified (Craig) DH: link i is `RotX(alpha) TransX(a) RotZ(theta) TransZ(d)`, and joint i adds
its value to `theta` (revolute) or `d` (prismatic). Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

__all__ = ["PSM_LND_DH", "TOOLTIP_R", "TURN", "DhJoint", "JointType"]


class JointType(Enum):
    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


@dataclass(frozen=True)
class DhJoint:
    """One modified-DH row with its joint limits (rad or m) and the dVRK trajectory generator's
    velocity (rad/s or m/s) and acceleration (rad/s² or m/s²) limits."""

    name: str
    joint_type: JointType
    alpha_rad: float
    a_m: float
    d_m: float
    theta_rad: float
    lower: float
    upper: float
    velocity_limit: float
    acceleration_limit: float

    def __post_init__(self) -> None:
        if not self.lower < self.upper:
            raise ValueError(f"{self.name}: lower limit {self.lower} must be below upper {self.upper}")
        if self.velocity_limit <= 0 or self.acceleration_limit <= 0:
            raise ValueError(f"{self.name}: velocity and acceleration limits must be positive")


HALF_PI = np.pi / 2
TURN = 2 * np.pi

# Trajectory limits are the dVRK PSM's defaults (sawIntuitiveResearchKit,
# `mtsIntuitiveResearchKitPSM::Init`, `m_trajectory_j`, trajectory ratio 1): outer yaw and pitch
# 90°/s and 90°/s², insertion 0.2 m/s and 0.2 m/s², roll and wrist 3 turns/s and 2 turns/s².
WRIST = (3 * TURN, 2 * TURN)  # roll, wrist pitch and yaw: velocity, acceleration
PSM_LND_DH: tuple[DhJoint, ...] = (
    DhJoint("outer_yaw", JointType.REVOLUTE, HALF_PI, 0.0, 0.0, HALF_PI, -1.588, 1.588, HALF_PI, HALF_PI),
    DhJoint("outer_pitch", JointType.REVOLUTE, -HALF_PI, 0.0, 0.0, -HALF_PI, -0.925, 0.925, HALF_PI, HALF_PI),
    DhJoint("outer_insertion", JointType.PRISMATIC, HALF_PI, 0.0, -0.4318, 0.0, 0.0, 0.24, 0.2, 0.2),
    DhJoint("outer_roll", JointType.REVOLUTE, 0.0, 0.0, 0.4162, 0.0, -4.538, 4.538, *WRIST),
    DhJoint(
        "outer_wrist_pitch",
        JointType.REVOLUTE,
        -HALF_PI,
        0.0,
        0.0,
        -HALF_PI,
        -1.396,
        1.396,
        3 * TURN,
        2 * TURN,
    ),
    DhJoint(
        "outer_wrist_yaw",
        JointType.REVOLUTE,
        -HALF_PI,
        0.0091,
        0.0,
        -HALF_PI,
        -1.396,
        1.396,
        3 * TURN,
        2 * TURN,
    ),
)

# Rotation from the last DH frame to the dVRK control point (on the wrist-yaw axis).
# In the control-point frame: z runs along the jaws, x along the jaw (and wrist-yaw) axis,
# y is the direction in which the jaws open and close.
TOOLTIP_R = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])
