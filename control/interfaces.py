"""The one arm interface and one camera interface; the controller depends only on these.

The in-process simulator (`houston.sim`) and the bus client implement them. Poses are (4, 4)
`T_world_tool` (the dVRK control point in the world frame); joints are (6,) as in
`houston.control.psm`; the jaw angle is the total opening in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Protocol, runtime_checkable

import numpy as np


class OperatingState(Enum):
    """CRTK operating states."""

    ENABLED = "ENABLED"
    DISABLED = "DISABLED"
    FAULT = "FAULT"


@dataclass(frozen=True)
class CommandResult:
    """What became of a command: accepted or not, why, and the value actually sent."""

    accepted: bool
    reason: str = ""
    sent: np.ndarray | None = None


@dataclass(frozen=True)
class CameraInfo:
    """Calibration in ROS `sensor_msgs/CameraInfo` convention (rectified, plumb_bob).

    K (3, 3) intrinsics, D (5,) distortion, R (3, 3) rectification, P (3, 4) projection; for the
    right camera of a rectified pair P[0, 3] = -fx * baseline_m.
    """

    width: int
    height: int
    K: np.ndarray
    P: np.ndarray
    frame_id: str
    D: np.ndarray = field(default_factory=lambda: np.zeros(5))
    R: np.ndarray = field(default_factory=lambda: np.eye(3))
    distortion_model: str = "plumb_bob"

    @property
    def baseline_m(self) -> float:
        """Stereo baseline (m) carried by P; 0 for a left or monocular camera."""
        return float(-self.P[0, 3] / self.P[0, 0])

    def to_ros_dict(self) -> dict[str, object]:
        """The calibration as the YAML dictionary that ROS `camera_calibration` writes."""

        def matrix(m: np.ndarray) -> dict[str, object]:
            rows, cols = (1, m.size) if m.ndim == 1 else m.shape
            return {"rows": rows, "cols": cols, "data": [float(v) for v in m.ravel()]}

        return {
            "image_width": self.width,
            "image_height": self.height,
            "camera_name": self.frame_id,
            "camera_matrix": matrix(self.K),
            "distortion_model": self.distortion_model,
            "distortion_coefficients": matrix(self.D),
            "rectification_matrix": matrix(self.R),
            "projection_matrix": matrix(self.P),
        }


@dataclass(frozen=True)
class Roi:
    """A sub-window of a camera image: top-left pixel (u0, v0) and size (px)."""

    u0: int
    v0: int
    width: int
    height: int

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"Roi: width and height must be positive, got {self.width}x{self.height}")


@dataclass(frozen=True)
class CameraImage:
    """An RGB image (H, W, 3) uint8 at simulated/robot time `stamp_s`, from window `roi`."""

    rgb: np.ndarray
    stamp_s: float
    frame_id: str
    roi: Roi


@runtime_checkable
class Camera(Protocol):
    """A calibrated camera with a known pose."""

    name: str

    @property
    def info(self) -> CameraInfo: ...

    @property
    def T_world_camera(self) -> np.ndarray: ...

    def read(self, roi: Roi | None = None) -> CameraImage:
        """The current image, or only the window `roi` of it."""
        ...


@runtime_checkable
class Arm(Protocol):
    """One PSM: encoder state, motion commands (with safety checks) and the jaw."""

    name: str

    @property
    def T_world_base(self) -> np.ndarray: ...

    def operating_state(self) -> OperatingState: ...

    def measured_jp(self) -> np.ndarray:
        """Encoder joint positions (6,)."""
        ...

    def setpoint_jp(self) -> np.ndarray:
        """Last commanded joint positions (6,)."""
        ...

    def measured_cp(self) -> np.ndarray:
        """Encoder (kinematic) pose of the control point, T_world_tool (4, 4)."""
        ...

    def jaw_measured(self) -> float:
        """Jaw opening (rad)."""
        ...

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        """Small joint step toward q (6,); refused beyond the per-command step bound."""
        ...

    def move_jp(self, q: np.ndarray) -> CommandResult:
        """Trajectory to q (6,) at the velocity limits."""
        ...

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        """Small Cartesian step toward a pose (4, 4)."""
        ...

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        """Trajectory to a pose (4, 4)."""
        ...

    def jaw_move(self, angle_rad: float) -> CommandResult:
        """Open or close the jaw to `angle_rad`."""
        ...

    def wait(self, timeout_s: float = 10.0) -> bool:
        """Block until the arm and jaw reach their goals; False on timeout (robot seconds)."""
        ...

    def hold(self) -> CommandResult:
        """Stop any motion of the arm and the jaw at once and hold where they are."""
        ...
