"""A rectified stereo pair's sanity check: in a pair whose right camera sits `baseline` to the
right of the left one, the scene shows further left in the right image (positive disparity) and
on the same rows. A swapped pair shows it further right; an unrectified one shifts rows.

The shift is the median one of corners matched between the two images (ORB), which the
textured background and the tools decide (corners, unlike edges and stripes, fix both
coordinates), taken relative to the images' principal points: windows cut
from a pair (their calibrations' cx differ by where each was cut) are judged as the whole pair
would be. A pair too plain to tell passes unchecked."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import CalibrationError

__all__ = [
    "MAX_CORNERS",
    "MAX_DESCRIPTOR_BITS",
    "MAX_ROW_SHIFT_PX",
    "MAX_WRONG_WAY_PX",
    "MIN_MATCHES",
    "PairShift",
    "check_rectified_pair",
    "pair_shift",
]

# Fewer matched corners than this and the images are too plain (or too different) to tell.
MIN_MATCHES = 12
# The most the scene may sit to the right (px) in the right image, and off the rows (px).
MAX_WRONG_WAY_PX = 1.0
MAX_ROW_SHIFT_PX = 2.0
# Corners looked for in each image, and the most a match's descriptors may differ (bits of 256).
MAX_CORNERS = 800
MAX_DESCRIPTOR_BITS = 48
_ORB_EDGE_PX = 15


@dataclass(frozen=True)
class PairShift:
    """Where the scene sits in the right image relative to the left (px, medians over matched
    corners: dx right, dy down) and how many corners matched."""

    dx_px: float
    dy_px: float
    matches: int


def pair_shift(rgb_left: np.ndarray, rgb_right: np.ndarray) -> PairShift:
    """The typical shift of matched corners between two (H, W, 3) images of the same size
    (NaN with 0 matches when no corner matches)."""
    grey = [cv2.cvtColor(np.ascontiguousarray(im), cv2.COLOR_RGB2GRAY) for im in (rgb_left, rgb_right)]
    orb = cv2.ORB.create(MAX_CORNERS, edgeThreshold=_ORB_EDGE_PX, patchSize=_ORB_EDGE_PX)
    (kp_l, des_l), (kp_r, des_r) = (orb.detectAndCompute(g, None) for g in grey)
    if des_l is None or des_r is None:
        return PairShift(float("nan"), float("nan"), 0)
    matches = [
        m
        for m in cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(des_l, des_r)
        if m.distance <= MAX_DESCRIPTOR_BITS
    ]
    if not matches:
        return PairShift(float("nan"), float("nan"), 0)
    d = np.array([np.subtract(kp_r[m.trainIdx].pt, kp_l[m.queryIdx].pt) for m in matches])
    return PairShift(float(np.median(d[:, 0])), float(np.median(d[:, 1])), len(matches))


def check_rectified_pair(
    rgb_left: np.ndarray, rgb_right: np.ndarray, principal_offset_px: float = 0.0
) -> PairShift:
    """The pair's shift, relative to `principal_offset_px` (the right image's principal point
    cx minus the left's, px: 0 for whole frames, the cut's difference for windows);
    CalibrationError if it is clearly swapped or not rectified."""
    measured = pair_shift(rgb_left, rgb_right)
    shift = PairShift(measured.dx_px - principal_offset_px, measured.dy_px, measured.matches)
    if shift.matches < MIN_MATCHES:
        return shift
    if shift.dx_px > MAX_WRONG_WAY_PX:
        raise CalibrationError(
            f"the left and right images look swapped: the scene sits {shift.dx_px:.0f} px further right"
            " in the right image (in a rectified pair it sits further left); pass them the other way round"
        )
    if abs(shift.dy_px) > MAX_ROW_SHIFT_PX:
        raise CalibrationError(
            f"the pair does not look rectified: the scene moves {shift.dy_px:+.1f} px across the rows"
            " between the images (rectify both with their camera_info first)"
        )
    return shift
