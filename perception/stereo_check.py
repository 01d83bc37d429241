"""A rectified stereo pair's sanity check: in a pair whose right camera sits `baseline` to the
right of the left one, the scene shows further left in the right image (positive disparity) and
on the same rows. A swapped pair shows it further right; an unrectified one shifts rows.

The shift is the dominant one between the two images (phase correlation on grey levels), which
the textured background decides; a pair too plain to tell passes unchecked."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import CalibrationError

# Below this phase-correlation peak the images are too plain (or too different) to tell.
MIN_RESPONSE = 0.03
# The most the dominant shift may be to the right (px) in the right image, and off the rows (px).
MAX_WRONG_WAY_PX = 1.0
MAX_ROW_SHIFT_PX = 2.0


@dataclass(frozen=True)
class PairShift:
    """Where the scene sits in the right image relative to the left (px: dx right, dy down) and
    how clearly (the phase-correlation peak, 0..1)."""

    dx_px: float
    dy_px: float
    response: float


def pair_shift(rgb_left: np.ndarray, rgb_right: np.ndarray) -> PairShift:
    """The dominant shift between two (H, W, 3) images of the same size."""
    grey = [
        cv2.cvtColor(np.ascontiguousarray(im), cv2.COLOR_RGB2GRAY).astype(np.float32)
        for im in (rgb_left, rgb_right)
    ]
    window = cv2.createHanningWindow((grey[0].shape[1], grey[0].shape[0]), cv2.CV_32F)
    (dx, dy), response = cv2.phaseCorrelate(grey[0], grey[1], window)
    return PairShift(float(dx), float(dy), float(response))


def check_rectified_pair(rgb_left: np.ndarray, rgb_right: np.ndarray) -> PairShift:
    """The pair's shift; CalibrationError if it is clearly swapped or not rectified."""
    shift = pair_shift(rgb_left, rgb_right)
    if shift.response < MIN_RESPONSE:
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
