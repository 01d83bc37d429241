"""The needle as the controller sees it: stereo windows around the holding gripper.

The window is centred on the gripper's *kinematically* projected position (encoder pose), as in
the paper; the estimate is returned in the world frame, with the holding jaw picking the tip.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from houston.core.interfaces import Arm, Camera
from houston.core.needle_state import NeedleState
from houston.core.transforms import inv_T
from houston.core.windows import GRIPPER_WINDOW_PX, stereo_windows
from houston.perception.estimator import StereoNeedleEstimator

__all__ = ["NeedleObserver", "Observer", "ObserverConfig", "needle_frame"]


class Observer(Protocol):
    """Anything that estimates the needle held by an arm, in the world frame."""

    radius_m: float

    def observe(self, holder: Arm) -> NeedleState: ...


@dataclass(frozen=True)
class ObserverConfig:
    """Window size (px) around the gripper in each stereo image."""

    window_width: int = GRIPPER_WINDOW_PX[0]
    window_height: int = GRIPPER_WINDOW_PX[1]


class NeedleObserver:
    """Estimates the needle held by an arm from the stereo pair, in the world frame."""

    def __init__(
        self,
        left: Camera,
        right: Camera,
        estimator: StereoNeedleEstimator,
        radius_m: float,
        config: ObserverConfig | None = None,
    ) -> None:
        self.left, self.right = left, right
        self.estimator = estimator
        self.radius_m = radius_m
        self.config = config or ObserverConfig()

    def observe(self, holder: Arm) -> NeedleState:
        """One estimate of the needle in `holder`'s jaws (world frame)."""
        T_world_left = self.left.T_world_camera
        tool_left = (inv_T(T_world_left) @ holder.measured_cp())[:3, 3]
        info_l, info_r = self.left.info, self.right.info
        roi_l, roi_r = stereo_windows(
            info_l, info_r, tool_left, self.config.window_width, self.config.window_height
        )
        image_l, image_r = self.left.read(roi_l), self.right.read(roi_r)
        state = self.estimator.estimate(
            image_l.rgb,
            image_r.rgb,
            info_l.window(roi_l),
            info_r.window(roi_r),
            self.radius_m,
            tool_left,
        )
        return state.transformed(T_world_left, "world")


def needle_frame(state: NeedleState) -> np.ndarray:
    """T_world_needle (4, 4) of a found state: origin c_p, z = c_n, x toward the tip c_t."""
    assert state.found and state.center is not None and state.normal is not None and state.tip is not None
    z = state.normal / np.linalg.norm(state.normal)
    x = state.tip - state.center
    x -= (x @ z) * z
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = state.center
    return T
