"""The simulated stereo camera's built-in depth: SGBM on its rectified pair (see `sgbm`)."""

from __future__ import annotations

import numpy as np

from houston.core.interfaces import Camera, CameraInfo, DepthImage, Roi
from houston.sim.sgbm import StereoDepthConfig, depth_from_strips, matching_strip
from houston.sim.world import SimWorld

__all__ = ["StereoDepthCamera", "stereo_depth"]


def stereo_depth(world: SimWorld, roi: Roi | None = None, cfg: StereoDepthConfig | None = None) -> np.ndarray:
    """Depth (H, W) float32 m of the left stereo camera's window `roi` (whole image if None), from
    the pair as the world's look draws it."""
    cfg = cfg or StereoDepthConfig()
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    roi = roi or left.full_roi
    strip = matching_strip(roi, cfg)
    rgb_l, rgb_r = world.render(left.name, strip).rgb, world.render(right.name, strip).rgb
    return depth_from_strips(rgb_l, rgb_r, roi, strip, left.fx, -right.tx_m, cfg)


class StereoDepthCamera:
    """The depth camera interface on a rectified pair behind the camera interface: the pair's
    images of the window widened by the disparity search range, matched by SGBM."""

    name = "stereo_depth"

    def __init__(self, left: Camera, right: Camera, cfg: StereoDepthConfig | None = None) -> None:
        self.left, self.right = left, right
        self.cfg = cfg or StereoDepthConfig()

    @property
    def info(self) -> CameraInfo:
        return self.left.info

    @property
    def T_world_camera(self) -> np.ndarray:
        return self.left.T_world_camera

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        info = self.left.info
        roi = roi or Roi(0, 0, info.width, info.height)
        strip = matching_strip(roi, self.cfg)
        left = self.left.read(strip)
        right = self.right.read(strip).rgb
        depth = depth_from_strips(
            left.rgb, right, roi, strip, info.P[0, 0], self.right.info.baseline_m, self.cfg
        )
        return DepthImage(depth, left.stamp_s, left.frame_id, roi)
