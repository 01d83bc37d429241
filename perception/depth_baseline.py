"""The paper's Depth-Based baseline: needle state from the stereo camera's depth image.

Back-project the depth window, crop a ball around the end effector, remove points on the
gripper (placed by forward kinematics, so cable error misplaces the mask as on the robot),
then fit the same RANSAC circle of known radius.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from houston.core.interfaces import CameraInfo
from houston.core.needle_state import NeedleState
from houston.perception.estimator import EstimatorConfig, state_from_cloud

__all__ = ["DepthBaselineConfig", "backproject", "depth_needle_state"]


@dataclass(frozen=True)
class DepthBaselineConfig:
    """Crop radius around the tool (m); gripper mask: distance (m) from the jaws' segment and
    the shaft's axis; the estimator settings shared with the RGB pipeline."""

    crop_radius_m: float = 0.035
    jaw_clearance_m: float = 0.004
    shaft_clearance_m: float = 0.007
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


def backproject(depth_m: np.ndarray, info: CameraInfo) -> np.ndarray:
    """Points (N, 3) in the optical frame of every finite depth pixel."""
    v, u = np.nonzero(np.isfinite(depth_m) & (depth_m > 0))
    z = depth_m[v, u].astype(float)
    fx, fy, cx, cy = info.P[0, 0], info.P[1, 1], info.P[0, 2], info.P[1, 2]
    return np.column_stack([(u - cx) / fx * z, (v - cy) / fy * z, z])


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip((points - a) @ ab / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def depth_needle_state(
    depth_m: np.ndarray,
    info: CameraInfo,
    T_camera_tool: np.ndarray,
    rcm_camera: np.ndarray,
    radius_m: float,
    cfg: DepthBaselineConfig | None = None,
) -> NeedleState:
    """Needle state in the camera frame from a depth window, the kinematic tool pose (4, 4) and
    the remote centre of motion (3,) the shaft passes through, both in the camera frame."""
    cfg = cfg or DepthBaselineConfig()
    points = backproject(depth_m, info)
    tool = T_camera_tool[:3, 3]
    z_axis = T_camera_tool[:3, 2]
    points = points[np.linalg.norm(points - tool, axis=1) < cfg.crop_radius_m]
    jaws = _segment_distance(points, tool - 0.004 * z_axis, tool + 0.011 * z_axis) < cfg.jaw_clearance_m
    shaft = _segment_distance(points, np.asarray(rcm_camera, float), tool) < cfg.shaft_clearance_m
    cloud = points[~(jaws | shaft)]
    return state_from_cloud(cloud, radius_m, tool, cfg.estimator, info.frame_id)
