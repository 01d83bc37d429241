"""The simulated stereo camera's built-in depth: SGBM on the rendered pair (see perception/sgbm)."""

from __future__ import annotations

import numpy as np

from houston.control.interfaces import Roi
from houston.perception.sgbm import StereoDepthConfig, depth_from_strips, matching_strip
from houston.sim.world import SimWorld


def stereo_depth(world: SimWorld, roi: Roi | None = None, cfg: StereoDepthConfig | None = None) -> np.ndarray:
    """Depth (H, W) float32 m of the left stereo camera's window `roi` (whole image if None)."""
    cfg = cfg or StereoDepthConfig()
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    roi = roi or left.full_roi
    strip = matching_strip(roi, cfg)
    rgb_l, rgb_r = world.render_model(left, strip).rgb, world.render_model(right, strip).rgb
    return depth_from_strips(rgb_l, rgb_r, roi, strip, left.fx, -right.tx_m, cfg)
