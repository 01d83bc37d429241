"""Stereo depth as a ZED-like camera computes it: semi-global block matching (OpenCV SGBM) on
the rectified pair, so it fails where real stereo matching fails: on the thin, low-texture,
specular wire. Invalid pixels are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi

__all__ = ["StereoDepthConfig", "depth_from_strips", "matching_strip", "sgbm_disparity"]


@dataclass(frozen=True)
class StereoDepthConfig:
    """SGBM settings: disparity search range (px, multiples of 16), block size (px, odd)."""

    min_disparity: int = 96
    num_disparities: int = 256
    block_size: int = 7
    uniqueness_ratio: int = 10
    speckle_window: int = 50
    speckle_range: int = 2

    def __post_init__(self) -> None:
        if self.num_disparities <= 0 or self.num_disparities % 16:
            raise ConfigError("stereo_depth.num_disparities: must be a positive multiple of 16")
        if self.block_size < 3 or self.block_size % 2 == 0:
            raise ConfigError("stereo_depth.block_size: must be odd and >= 3")


def sgbm_disparity(left_rgb: np.ndarray, right_rgb: np.ndarray, cfg: StereoDepthConfig) -> np.ndarray:
    """Disparity (H, W) float32 px of the left image, NaN where matching failed."""
    matcher = cv2.StereoSGBM.create(
        minDisparity=cfg.min_disparity,
        numDisparities=cfg.num_disparities,
        blockSize=cfg.block_size,
        P1=8 * 3 * cfg.block_size**2,
        P2=32 * 3 * cfg.block_size**2,
        uniquenessRatio=cfg.uniqueness_ratio,
        speckleWindowSize=cfg.speckle_window,
        speckleRange=cfg.speckle_range,
        mode=cv2.STEREO_SGBM_MODE_SGBM,
    )
    raw = matcher.compute(
        cv2.cvtColor(left_rgb, cv2.COLOR_RGB2GRAY), cv2.cvtColor(right_rgb, cv2.COLOR_RGB2GRAY)
    )
    disparity = raw.astype(np.float32) / 16.0
    disparity[raw < (cfg.min_disparity * 16)] = np.nan
    return disparity


def matching_strip(roi: Roi, cfg: StereoDepthConfig) -> Roi:
    """The window widened leftward by the disparity search range, so every pixel of `roi` can
    find its match."""
    u0 = max(0, roi.u0 - (cfg.min_disparity + cfg.num_disparities))
    return Roi(u0, roi.v0, roi.u0 + roi.width - u0, roi.height)


def depth_from_strips(
    left_rgb: np.ndarray,
    right_rgb: np.ndarray,
    roi: Roi,
    strip: Roi,
    fx: float,
    baseline_m: float,
    cfg: StereoDepthConfig,
) -> np.ndarray:
    """Depth (H, W) float32 m of the window `roi` from both cameras' images of `strip`."""
    disparity = sgbm_disparity(left_rgb, right_rgb, cfg)[:, roi.u0 - strip.u0 :]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (fx * baseline_m / disparity).astype(np.float32)
