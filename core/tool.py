"""The shape of the Large Needle Driver 400006 on a PSM: shaft, wrist, jaws and grip depth.

One model, read by the generated URDF (so pybullet and pinocchio), the console's meshes, the
simulator's grasp rule, the grasp policies' crops and the ray caster (`houston.sim.raycast`, which
draws these sizes its own way: pins for the wrist balls, tapered jaws). The sizes are those of the
simulator's URDF, on whose pybullet render every measured figure was made.

Frames: the shaft runs along z of the roll link from the wrist-pitch joint toward the remote
centre of motion (RCM); each wrist link carries a ball on its joint axis; the jaws are hinged
on the control point, z along the jaws, x along the jaw (wrist-yaw) axis and y the direction in
which they open and close (`houston.core.dh.TOOLTIP_R`). Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from houston.core.dh import TURN
from houston.core.errors import ConfigError

__all__ = ["LND", "LND_JAW", "JawSpec", "ToolSpec"]


def _require_positive(owner: object, names: tuple[str, ...]) -> None:
    """Raise ConfigError naming the first of `names` (fields of `owner`) that is not a finite
    positive number."""
    for name in names:
        value = getattr(owner, name)
        if not (np.isfinite(value) and value > 0):
            raise ConfigError(f"{type(owner).__name__}.{name}: must be finite and positive, got {value!r}")


@dataclass(frozen=True)
class JawSpec:
    """The Large Needle Driver's jaws: their box, angle limits, speed and the grip depth.

    Each jaw is a box `width_m` along x, `thickness_m` along y and `length_m` along z from the
    hinge (z = 0), centred on the hinge axis; the jaw angle is the angle between the two jaws,
    each turning by half of it."""

    lower_rad: float = -0.698
    """Least jaw angle the arm accepts (rad; negative squeezes a grasp)."""
    upper_rad: float = 1.396
    """Largest jaw angle the arm accepts (rad)."""
    open_rad: float = np.deg2rad(60.0)
    """Jaw angle of open jaws, before a grasp and to release one (rad)."""
    closed_rad: float = np.deg2rad(-20.0)
    """Jaw angle commanded to close the jaws on the wire (rad; below 0 so that they squeeze)."""
    length_m: float = 0.0102
    """Length of each jaw from the hinge to the tip, along z (m)."""
    width_m: float = 0.0025
    """Width of each jaw along x, the hinge axis (m)."""
    thickness_m: float = 0.0012
    """Thickness of each jaw along y, the closing direction (m)."""
    grip_depth_m: float = 0.006
    """Where a grasp holds the wire, along the jaws from the control point (m): the start
    configurations put it there, the handover aims it there and the grasp policies' crops
    centre on it."""
    velocity_limit: float = 3 * TURN
    """The dVRK trajectory generator's jaw speed limit (rad/s)."""
    acceleration_limit: float = 2 * TURN
    """The dVRK trajectory generator's jaw acceleration limit (rad/s²)."""

    def __post_init__(self) -> None:
        _require_positive(
            self,
            ("length_m", "width_m", "thickness_m", "grip_depth_m", "velocity_limit", "acceleration_limit"),
        )
        if not self.lower_rad <= self.closed_rad < self.open_rad <= self.upper_rad:
            raise ConfigError(
                "JawSpec: need lower_rad <= closed_rad < open_rad <= upper_rad, got "
                f"{self.lower_rad}, {self.closed_rad}, {self.open_rad}, {self.upper_rad}"
            )
        if not self.grip_depth_m < self.length_m:
            raise ConfigError(
                f"JawSpec.grip_depth_m: must lie within the jaw length {self.length_m},"
                f" got {self.grip_depth_m}"
            )

    def grip_point(self, T_world_tool: np.ndarray) -> np.ndarray:
        """Where a grasp holds the wire (world, m, (3,)) for jaws at T_world_tool (4, 4): the grip
        depth along the jaws from the control point."""
        return T_world_tool[:3, 3] + T_world_tool[:3, 2] * self.grip_depth_m


@dataclass(frozen=True)
class ToolSpec:
    """The PSM tool: a shaft tube, a ball on each wrist joint and the jaws (`JawSpec`)."""

    shaft_diameter_m: float = 0.0084
    """Outer diameter of the shaft tube (m)."""
    shaft_length_m: float = 0.30
    """Length of the shaft tube from the wrist-pitch joint toward and past the RCM (m)."""
    wrist_pitch_radius_m: float = 0.0035
    """Radius of the ball on the wrist-pitch joint (m)."""
    wrist_yaw_radius_m: float = 0.003
    """Radius of the ball on the wrist-yaw joint (m), on which the jaws are hinged."""
    jaw: JawSpec = field(default_factory=JawSpec)
    """The jaws."""

    def __post_init__(self) -> None:
        _require_positive(self, tuple(f.name for f in fields(self) if f.name != "jaw"))
        # The wrist and the jaws pass through the cannula behind the shaft.
        for name, size_m in (
            ("wrist_pitch_radius_m", 2 * self.wrist_pitch_radius_m),
            ("wrist_yaw_radius_m", 2 * self.wrist_yaw_radius_m),
        ):
            if size_m > self.shaft_diameter_m:
                raise ConfigError(f"ToolSpec.{name}: the ball must fit within the shaft's diameter")
        if np.hypot(self.jaw.width_m, self.jaw.thickness_m) > self.shaft_diameter_m:
            raise ConfigError("ToolSpec.jaw: the closed jaws must fit within the shaft's diameter")


LND = ToolSpec()
"""The Large Needle Driver as the simulator models it."""
LND_JAW: JawSpec = LND.jaw
"""Its jaws."""
