"""The Depth-Based Presentation baseline's observer: the needle from the stereo pair's depth.

Same window around the holding gripper as the RGB observer; depth from the stereo camera's own
matcher (the depth camera interface), the gripper masked by forward kinematics, then the same
RANSAC circle of known radius.
"""

from __future__ import annotations

from houston.control.needle_observer import ObserverConfig
from houston.core.interfaces import Arm, Camera, DepthCamera
from houston.core.needle_state import NeedleState
from houston.core.transforms import inv_T
from houston.core.windows import stereo_windows
from houston.perception.depth_baseline import DepthBaselineConfig, depth_needle_state

__all__ = ["DepthNeedleObserver"]


class DepthNeedleObserver:
    """Estimates the needle held by an arm from stereo depth, in the world frame."""

    def __init__(
        self,
        left: Camera,
        right: Camera,
        depth_camera: DepthCamera,
        radius_m: float,
        config: ObserverConfig | None = None,
        depth: DepthBaselineConfig | None = None,
    ) -> None:
        self.left, self.right, self.depth_camera = left, right, depth_camera
        self.radius_m = radius_m
        self.config = config or ObserverConfig()
        self.depth = depth or DepthBaselineConfig()

    def observe(self, holder: Arm) -> NeedleState:
        """One estimate of the needle in `holder`'s jaws (world frame)."""
        T_left_world = inv_T(self.left.T_world_camera)
        T_left_tool = T_left_world @ holder.measured_cp()
        rcm_left = (T_left_world @ holder.T_world_base)[:3, 3]
        roi, _ = stereo_windows(
            self.left.info,
            self.right.info,
            T_left_tool[:3, 3],
            self.config.window_width,
            self.config.window_height,
        )
        depth_m = self.depth_camera.read_depth(roi).depth_m
        state = depth_needle_state(
            depth_m, self.left.info.window(roi), T_left_tool, rcm_left, self.radius_m, self.depth
        )
        return state.transformed(self.left.T_world_camera, "world")
