"""Pinhole camera models of the bench (ROS optical frames) and their pybullet matrices.

A sub-window (`Roi`) of a camera renders with the same focal length and a shifted principal
point, so a crop costs only its own pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.bench import CameraConfig
from houston.core.interfaces import CameraInfo, Roi
from houston.core.transforms import inv_T, make_T

__all__ = ["CameraModel", "camera_from_config", "stereo_pair_from_config"]

# OpenGL cameras look along -z with y up; ROS optical frames look along +z with y down.
_T_OPTICAL_GL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class CameraModel:
    """A rectified pinhole camera: size (px), focal lengths and principal point (px), pose, clip
    planes (m) and, for the right camera of a pair, `tx_m` = -baseline (P[0, 3] = fx * tx_m)."""

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    T_world_camera: np.ndarray
    near_m: float
    far_m: float
    tx_m: float = 0.0

    @property
    def full_roi(self) -> Roi:
        """The whole image."""
        return Roi(0, 0, self.width, self.height)

    @property
    def info(self) -> CameraInfo:
        """ROS calibration of the whole image."""
        K = np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])
        P = np.hstack([K, np.array([[self.fx * self.tx_m], [0.0], [0.0]])])
        return CameraInfo(self.width, self.height, K, P, frame_id=f"{self.name}_optical")

    def project(self, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) (u right, v down) and depths (N,) (m) of world points (N, 3)."""
        pts = np.asarray(points_world, dtype=float).reshape(-1, 3)
        T = inv_T(self.T_world_camera)
        pc = pts @ T[:3, :3].T + T[:3, 3]
        return self.info.project(pc), pc[:, 2]

    def view_matrix(self) -> list[float]:
        """pybullet view matrix (column-major 16)."""
        T_gl_world = inv_T(self.T_world_camera @ _T_OPTICAL_GL)
        return [float(v) for v in T_gl_world.T.ravel()]

    def projection_matrix(self, roi: Roi) -> list[float]:
        """pybullet projection matrix (column-major 16) of the window `roi`."""
        w, h = roi.width, roi.height
        # OpenGL measures from the image edge, OpenCV/ROS from the first pixel's centre.
        cx, cy = self.cx + 0.5 - roi.u0, self.cy + 0.5 - roi.v0
        n, f = self.near_m, self.far_m
        P = np.array(
            [
                [2 * self.fx / w, 0.0, 1 - 2 * cx / w, 0.0],
                [0.0, 2 * self.fy / h, 2 * cy / h - 1, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )
        return [float(v) for v in P.T.ravel()]

    def depth_from_zbuffer(self, zbuffer: np.ndarray) -> np.ndarray:
        """Metric z-depth (m) from pybullet's depth buffer values in [0, 1]."""
        n, f = self.near_m, self.far_m
        return (f * n / (f - (f - n) * zbuffer)).astype(np.float32)


def camera_from_config(cfg: CameraConfig) -> CameraModel:
    """The (left, for a pair) camera of a config, principal point at the image centre."""
    return CameraModel(
        cfg.name if cfg.baseline_m == 0 else f"{cfg.name}_left",
        cfg.width,
        cfg.height,
        cfg.fx,
        cfg.fy,
        (cfg.width - 1) / 2,
        (cfg.height - 1) / 2,
        cfg.T_world_camera,
        cfg.near_m,
        cfg.far_m,
    )


def stereo_pair_from_config(cfg: CameraConfig) -> tuple[CameraModel, CameraModel]:
    """Left and right cameras of a rectified pair; the right sits `baseline_m` along left x."""
    left = camera_from_config(cfg)
    T_left_right = make_T(p=np.array([cfg.baseline_m, 0.0, 0.0]))
    right = CameraModel(
        f"{cfg.name}_right",
        left.width,
        left.height,
        left.fx,
        left.fy,
        left.cx,
        left.cy,
        left.T_world_camera @ T_left_right,
        left.near_m,
        left.far_m,
        tx_m=-cfg.baseline_m,
    )
    return left, right
