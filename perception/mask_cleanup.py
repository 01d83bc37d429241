"""Mask clean-up before the row peaks: connected needle regions smaller than a few pixels are
speckle (drape grain, highlights, compression blocks), not wire, and each would add stray
stereo points for RANSAC to fit a ghost circle through.

A needle in view is one arc, or a few pieces where the jaws cover it, each tens of pixels long;
`drop_small_components` keeps the regions of at least `min_pixels` pixels (8-connected).
"""

from __future__ import annotations

import cv2
import numpy as np

from houston.core.errors import ConfigError

__all__ = ["CONNECTIVITY", "drop_small_components"]

# Needle regions (and the coarse pass's candidates, `houston.perception.coarse_fine`) are taken
# apart as 8-connected components: a 1 px wide diagonal wire stays one region.
CONNECTIVITY = 8


def drop_small_components(mask: np.ndarray, min_pixels: int) -> np.ndarray:
    """(H, W) bool mask without its 8-connected regions of fewer than `min_pixels` (>= 0)
    pixels; `min_pixels` 0 or 1 returns the mask as it is."""
    if min_pixels < 0:
        raise ConfigError(f"min_pixels must be >= 0, got {min_pixels}")
    mask = np.asarray(mask, dtype=bool)
    if min_pixels <= 1 or not mask.any():
        return mask
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=CONNECTIVITY)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_pixels
    keep[0] = False  # the background
    return keep[np.asarray(labels, dtype=np.int32)]
