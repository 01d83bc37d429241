"""The one arm interface and one camera interface; the controller depends only on these.

The in-process simulator (`houston.sim`) and the bus client implement them. Poses are (4, 4)
`T_world_tool` (the dVRK control point in the world frame); joints are (6,) as in
`houston.core.psm`; the jaw angle is the total opening in radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Generic, Protocol, TypeVar, runtime_checkable

import numpy as np

from houston.core.errors import CalibrationError

__all__ = [
    "IN_FRONT_M",
    "Arm",
    "ArmWrapper",
    "Camera",
    "CameraImage",
    "CameraInfo",
    "CameraWrapper",
    "CommandResult",
    "DepthCamera",
    "DepthCameraWrapper",
    "DepthImage",
    "OperatingState",
    "Roi",
    "stereo_baseline_m",
]

# A point is drawn by a camera only this far (m) or farther in front of it (`CameraInfo.project_left`).
IN_FRONT_M = 1e-6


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

    def project_left(self, points_left: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of points (N, 3) in the *left* optical frame (m) through P, the baseline
        in (for the right camera of a rectified pair, where the left frame's points land in its
        image); NaN for points not in front of the camera (depth ≤ IN_FRONT_M)."""
        p = np.asarray(points_left, dtype=float).reshape(-1, 3)
        h = np.column_stack([p, np.ones(len(p))]) @ self.P.T
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = h[:, :2] / h[:, 2:3]
        uv[h[:, 2] <= IN_FRONT_M] = np.nan
        return uv

    def project(self, points_camera: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) (u right, v down) of points (N, 3) in this camera's optical frame (m);
        inf or NaN for points at z = 0."""
        p = np.asarray(points_camera, dtype=float).reshape(-1, 3)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.P[0, 0] * p[:, 0] / p[:, 2] + self.P[0, 2]
            v = self.P[1, 1] * p[:, 1] / p[:, 2] + self.P[1, 2]
        return np.stack([u, v], axis=-1)

    def window(self, roi: Roi) -> CameraInfo:
        """Calibration of a window of this camera: the principal point shifted by its corner."""
        K, P = self.K.copy(), self.P.copy()
        K[0, 2] -= roi.u0
        K[1, 2] -= roi.v0
        P[0, 2] -= roi.u0
        P[1, 2] -= roi.v0
        return CameraInfo(roi.width, roi.height, K, P, self.frame_id, self.D, self.R, self.distortion_model)

    def to_json(self) -> dict[str, Any]:
        """The calibration fields a dataset manifest stores (size, K, P)."""
        return {"width": self.width, "height": self.height, "K": self.K.tolist(), "P": self.P.tolist()}

    @staticmethod
    def from_json(data: dict[str, Any], frame_id: str = "") -> CameraInfo:
        """The calibration of a manifest entry (`to_json`'s fields)."""
        return CameraInfo(
            int(data["width"]), int(data["height"]), np.array(data["K"]), np.array(data["P"]), frame_id
        )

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


def stereo_baseline_m(left: CameraInfo, right: CameraInfo) -> float:
    """Baseline (m) of a rectified pair from the right projection matrix; CalibrationError if
    there is none or the focal lengths differ."""
    fx = right.P[0, 0]
    baseline = -(right.P[0, 3] - left.P[0, 3]) / fx
    if not np.isfinite(baseline) or baseline <= 0:
        raise CalibrationError(
            "the right camera's projection matrix carries no baseline (P[0,3] must be -fx * baseline < 0)"
        )
    if abs(left.P[0, 0] - right.P[0, 0]) > 1e-6 * fx or abs(left.P[1, 1] - right.P[1, 1]) > 1e-6 * fx:
        raise CalibrationError(
            "left and right projection matrices have different focal lengths: not rectified"
        )
    return float(baseline)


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

    def slices(self) -> tuple[slice, slice]:
        """(rows, columns) of the window in its image: `image[roi.slices()]`."""
        return slice(self.v0, self.v0 + self.height), slice(self.u0, self.u0 + self.width)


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


@dataclass(frozen=True)
class DepthImage:
    """A depth image (H, W) float32 in metres along the optical axis, NaN where the camera has
    no depth, at time `stamp_s`, from window `roi` of the camera's image."""

    depth_m: np.ndarray
    stamp_s: float
    frame_id: str
    roi: Roi


@runtime_checkable
class DepthCamera(Protocol):
    """A camera's built-in depth (a stereo camera's own matcher, as a ZED computes it), in the
    frame and calibration of its left image."""

    name: str

    @property
    def info(self) -> CameraInfo: ...

    @property
    def T_world_camera(self) -> np.ndarray: ...

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        """The current depth, or only the window `roi` of it."""
        ...


@runtime_checkable
class Arm(Protocol):
    """One PSM: encoder state, motion commands (with safety checks) and the jaw."""

    @property
    def name(self) -> str: ...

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


CameraT = TypeVar("CameraT", Camera, DepthCamera)


class _CameraPassThrough(Generic[CameraT]):
    """Around a camera (image or depth): its name, calibration, pose and any other attribute pass
    through to the wrapped one."""

    def __init__(self, camera: CameraT) -> None:
        self._camera: CameraT = camera
        self.name = camera.name

    def __getattr__(self, name: str) -> Any:
        return getattr(self._camera, name)

    @property
    def inner(self) -> CameraT:
        """The wrapped camera."""
        return self._camera

    @property
    def info(self) -> CameraInfo:
        return self._camera.info

    @property
    def T_world_camera(self) -> np.ndarray:
        return self._camera.T_world_camera


class CameraWrapper(_CameraPassThrough[Camera]):
    """A camera around another: everything passes through; a subclass overrides `read`
    (`ListenedCamera`, `ClockedCamera`)."""

    def read(self, roi: Roi | None = None) -> CameraImage:
        return self._camera.read(roi)


class DepthCameraWrapper(_CameraPassThrough[DepthCamera]):
    """A depth camera around another: everything passes through; a subclass overrides
    `read_depth` (`ClockedDepthCamera`)."""

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        return self._camera.read_depth(roi)


class ArmWrapper:
    """An arm around another: every Arm method, and any other attribute, passes through to the
    wrapped arm; a subclass overrides the commands it guards (`SafeArm`, `StoppableArm`)."""

    def __init__(self, arm: Arm) -> None:
        self._arm = arm

    def __getattr__(self, name: str) -> Any:
        return getattr(self._arm, name)

    @property
    def inner(self) -> Arm:
        """The wrapped arm."""
        return self._arm

    @property
    def name(self) -> str:
        return self._arm.name

    @property
    def T_world_base(self) -> np.ndarray:
        return self._arm.T_world_base

    def operating_state(self) -> OperatingState:
        return self._arm.operating_state()

    def measured_jp(self) -> np.ndarray:
        return self._arm.measured_jp()

    def setpoint_jp(self) -> np.ndarray:
        return self._arm.setpoint_jp()

    def measured_cp(self) -> np.ndarray:
        return self._arm.measured_cp()

    def jaw_measured(self) -> float:
        return self._arm.jaw_measured()

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._arm.servo_jp(q)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._arm.move_jp(q)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._arm.servo_cp(T_world_tool)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._arm.move_cp(T_world_tool)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        return self._arm.jaw_move(angle_rad)

    def wait(self, timeout_s: float = 10.0) -> bool:
        return self._arm.wait(timeout_s)

    def hold(self) -> CommandResult:
        return self._arm.hold()
