"""`houston estimate`: the needle state from a stereo pair on disk (a user's own camera)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from houston.core.errors import CalibrationError, HoustonError
from houston.core.interfaces import stereo_baseline_m
from houston.core.needle_state import NeedleState
from houston.perception.calibration_yaml import read_camera_info
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.segnet import Segmenter
from houston.perception.stereo_check import check_rectified_pair


def _read_rgb(path: Path) -> np.ndarray:
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise HoustonError(f"cannot read image {path}")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def parse_point(text: str) -> np.ndarray:
    """`X,Y,Z` (m) as a (3,) array."""
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise HoustonError(f"--gripper must be X,Y,Z in metres, got {text!r}") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise HoustonError(f"--gripper must be three finite numbers X,Y,Z, got {text!r}")
    return values


def estimate_files(
    left: Path,
    right: Path,
    left_info: Path,
    right_info: Path,
    radius_m: float,
    gripper: np.ndarray | None = None,
    weights: Path | None = None,
) -> NeedleState:
    """Needle state in the left camera's optical frame; HoustonError on bad input."""
    if not (np.isfinite(radius_m) and 0.001 <= radius_m <= 0.05):
        raise HoustonError(f"--radius must be within 0.001..0.05 m, got {radius_m}")
    info_l, info_r = read_camera_info(left_info), read_camera_info(right_info)
    stereo_baseline_m(info_l, info_r)
    rgb_l, rgb_r = _read_rgb(left), _read_rgb(right)
    if rgb_l.shape != rgb_r.shape:
        raise HoustonError(
            f"left image is {rgb_l.shape[1]}x{rgb_l.shape[0]}, "
            f"right is {rgb_r.shape[1]}x{rgb_r.shape[0]}: a stereo pair must match"
        )
    for name, rgb, info in (("left", rgb_l, info_l), ("right", rgb_r, info_r)):
        if (rgb.shape[1], rgb.shape[0]) != (info.width, info.height):
            raise CalibrationError(
                f"{name} image is {rgb.shape[1]}x{rgb.shape[0]} "
                f"but its calibration says {info.width}x{info.height}"
            )
    check_rectified_pair(rgb_l, rgb_r)
    estimator = StereoNeedleEstimator(Segmenter(weights))
    return estimator.estimate(rgb_l, rgb_r, info_l, info_r, radius_m, gripper)
