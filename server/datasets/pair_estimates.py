"""`houston estimate`: the needle state from stereo pairs on disk (a user's own camera, or the
folders `houston snapshot --stereo` writes, scored against their truth)."""

from __future__ import annotations

import logging
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import CalibrationError, HoustonError
from houston.core.interfaces import CameraInfo, stereo_baseline_m
from houston.core.needle_state import NeedleState
from houston.core.windows import GRIPPER_WINDOW_PX, stereo_windows
from houston.perception.calibration_yaml import read_camera_info
from houston.perception.coarse_fine import detected_segmenter
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.evaluation import NeedleErrors, needle_errors
from houston.perception.pair_folder import (
    GRIPPER_FILE,
    LEFT_IMAGE,
    LEFT_INFO,
    RIGHT_IMAGE,
    RIGHT_INFO,
    read_gripper_file,
)
from houston.perception.segnet import Segmenter
from houston.perception.stereo_check import check_rectified_pair

__all__ = [
    "ERROR_DECIMALS",
    "MAX_RADIUS_M",
    "MIN_RADIUS_M",
    "POINT_DECIMALS",
    "FolderSummary",
    "PairEstimate",
    "StereoPair",
    "check_radius",
    "estimate_files",
    "estimate_pair_folder",
    "gripper_window",
    "load_pair",
    "make_estimator",
    "parse_point",
]

log = logging.getLogger(__name__)

# The needle radii `--radius` (or a snapshot's radius_m) may give (m).
MIN_RADIUS_M = 0.001
MAX_RADIUS_M = 0.05
# Decimals of a printed coordinate (m; 0.1 mm) and of a printed error (mm, deg).
POINT_DECIMALS = 4
ERROR_DECIMALS = 2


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


def check_radius(radius_m: float) -> None:
    """HoustonError unless `radius_m` is a needle radius `houston estimate` takes."""
    if not (np.isfinite(radius_m) and MIN_RADIUS_M <= radius_m <= MAX_RADIUS_M):
        raise HoustonError(f"--radius must be within {MIN_RADIUS_M}..{MAX_RADIUS_M} m, got {radius_m}")


@dataclass(frozen=True)
class StereoPair:
    """A rectified pair read from disk and checked: RGB images (H, W, 3) uint8, calibrations."""

    rgb_left: np.ndarray
    rgb_right: np.ndarray
    info_left: CameraInfo
    info_right: CameraInfo


def load_pair(left: Path, right: Path, left_info: Path, right_info: Path) -> StereoPair:
    """The pair in the four files; HoustonError (CalibrationError) naming what is wrong: an
    unreadable file, no baseline, sizes that differ, a pair surely swapped or unrectified (one
    the check cannot be sure of is logged as a warning and read)."""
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
    shift = check_rectified_pair(rgb_l, rgb_r, float(info_r.P[0, 2] - info_l.P[0, 2]))
    if shift.warning:
        log.warning("%s and %s: %s", left, right, shift.warning)
    return StereoPair(rgb_l, rgb_r, info_l, info_r)


def gripper_window(pair: StereoPair, gripper_m: np.ndarray) -> StereoPair:
    """The pair cut to the windows (`GRIPPER_WINDOW_PX`, on the same rows) that show the
    gripper at `gripper_m` (3,) in the left optical frame, with the windows' calibrations: the
    part of the frame the controller itself segments, where a needle held there is."""
    roi_l, roi_r = stereo_windows(pair.info_left, pair.info_right, gripper_m, *GRIPPER_WINDOW_PX)
    return StereoPair(
        pair.rgb_left[roi_l.slices()],
        pair.rgb_right[roi_r.slices()],
        pair.info_left.window(roi_l),
        pair.info_right.window(roi_r),
    )


def _estimate(
    estimator: StereoNeedleEstimator,
    pair: StereoPair,
    radius_m: float,
    gripper: np.ndarray | None,
    full_frame: bool,
) -> NeedleState:
    """The estimate on the gripper's window when a gripper is given (unless `full_frame`),
    else on the whole pair."""
    if gripper is not None and not full_frame:
        if gripper[2] <= 0:
            raise HoustonError(f"--gripper must be in front of the left camera (Z > 0), got Z = {gripper[2]}")
        pair = gripper_window(pair, gripper)
    return estimator.estimate(
        pair.rgb_left, pair.rgb_right, pair.info_left, pair.info_right, radius_m, gripper
    )


def make_estimator(weights: Path | None = None) -> StereoNeedleEstimator:
    """The estimator `houston estimate` runs, on segmentation `weights` (None: the shipped ones)
    behind the shipped patch detector, on full frames and gripper windows alike."""
    return StereoNeedleEstimator(detected_segmenter(Segmenter(weights)))


def estimate_files(
    left: Path,
    right: Path,
    left_info: Path,
    right_info: Path,
    radius_m: float,
    gripper: np.ndarray | None = None,
    weights: Path | None = None,
    full_frame: bool = False,
) -> NeedleState:
    """Needle state in the left camera's optical frame, found in the window around `gripper`
    when it is given (unless `full_frame`); HoustonError on bad input."""
    check_radius(radius_m)
    pair = load_pair(left, right, left_info, right_info)
    return _estimate(make_estimator(weights), pair, radius_m, gripper, full_frame)


def _vector(v: np.ndarray | None) -> str:
    return "none" if v is None else "[" + ", ".join(f"{x:.{POINT_DECIMALS}f}" for x in v) + "]"


def _finite(value: float) -> float | None:
    """`value` rounded for a report, None for NaN (JSON has no NaN)."""
    return round(value, ERROR_DECIMALS + 2) if np.isfinite(value) else None


def _error_text(errors: NeedleErrors) -> str:
    tip = f"{errors.tip_mm:.{ERROR_DECIMALS}f} mm" if np.isfinite(errors.tip_mm) else "none (no gripper)"
    return (
        f"centre {errors.center_mm:.{ERROR_DECIMALS}f} mm, "
        f"normal {errors.normal_deg:.{ERROR_DECIMALS}f} deg, tip {tip}"
    )


@dataclass(frozen=True)
class PairEstimate:
    """One snapshot folder's outcome: its name (the folder's path), the state (None: the pair
    could not be read or was refused, `problem` says why) and, where gripper.json has the truth
    and the needle was found, its errors."""

    name: str
    state: NeedleState | None
    errors: NeedleErrors | None = None
    problem: str = ""

    def to_json(self) -> dict[str, Any]:
        """The pair's `houston estimate --dir --json` line: `pair`, then `error`, or the state's
        fields and, when scored, `errors` (center_mm, normal_deg, tip_mm)."""
        if self.state is None:
            return {"pair": self.name, "error": self.problem}
        out: dict[str, Any] = {"pair": self.name, **self.state.to_json()}
        if self.errors is not None:
            out["errors"] = {
                "center_mm": _finite(self.errors.center_mm),
                "normal_deg": _finite(self.errors.normal_deg),
                "tip_mm": _finite(self.errors.tip_mm),
            }
        return out

    def line(self) -> str:
        """The pair's line of `houston estimate --dir`."""
        if self.state is None:
            return f"{self.name}: error: {self.problem}"
        s = self.state
        if not s.found:
            return f"{self.name}: no needle: {s.reason}"
        text = (
            f"{self.name}: needle found: centre {_vector(s.center)} m, normal {_vector(s.normal)}, "
            f"tip {_vector(s.tip)}; {s.inliers} inliers of {s.points} points, confidence {s.confidence:.2f}"
        )
        return text + (f"; against truth: {_error_text(self.errors)}" if self.errors is not None else "")


def estimate_pair_folder(
    folder: Path, estimator: StereoNeedleEstimator, radius_m: float | None = None, full_frame: bool = False
) -> PairEstimate:
    """Estimate the snapshot in `folder` (its four files and, if there, gripper.json: the
    gripper, whose window is segmented unless `full_frame`, the radius unless `radius_m`
    overrides it, the truth). A pair that cannot be read or is refused comes back with its
    `problem`, never as an exception."""
    name = str(folder)
    try:
        gripper = read_gripper_file(folder / GRIPPER_FILE) if (folder / GRIPPER_FILE).exists() else None
        radius = radius_m if radius_m is not None else (gripper.radius_m if gripper else None)
        if radius is None:
            raise HoustonError(f"{folder / GRIPPER_FILE} gives no radius_m: pass --radius")
        check_radius(radius)
        missing = [f for f in (LEFT_IMAGE, RIGHT_IMAGE, LEFT_INFO, RIGHT_INFO) if not (folder / f).exists()]
        if missing:
            raise HoustonError(f"{folder}: missing {', '.join(missing)}")
        pair = load_pair(folder / LEFT_IMAGE, folder / RIGHT_IMAGE, folder / LEFT_INFO, folder / RIGHT_INFO)
        point = gripper.gripper_m if gripper else None
        state = _estimate(estimator, pair, radius, point, full_frame)
    except HoustonError as exc:
        return PairEstimate(name, None, problem=str(exc))
    truth = gripper.truth if gripper else None
    errors = None
    if state.found and truth is not None:
        errors = needle_errors(state, truth.T_left_needle(), truth.radius_m)
    return PairEstimate(name, state, errors)


@dataclass(frozen=True)
class FolderSummary:
    """The pairs of a `--dir` run: how many, found, unreadable (or refused: swapped, unrectified),
    scored against truth, and the median errors of the scored ones (centre mm, normal deg, tip
    mm; NaN: none)."""

    pairs: int
    detections: int
    unreadable: int
    scored: int
    center_mm_median: float
    normal_deg_median: float
    tip_mm_median: float

    @staticmethod
    def of(results: list[PairEstimate]) -> FolderSummary:
        """The summary of each pair's outcome."""
        errors = [r.errors for r in results if r.errors is not None]

        def median(values: list[float]) -> float:
            kept = [v for v in values if np.isfinite(v)]
            return statistics.median(kept) if kept else float("nan")

        return FolderSummary(
            len(results),
            sum(r.state is not None and r.state.found for r in results),
            sum(r.state is None for r in results),
            len(errors),
            median([e.center_mm for e in errors]),
            median([e.normal_deg for e in errors]),
            median([e.tip_mm for e in errors]),
        )

    def to_json(self) -> dict[str, Any]:
        """The last line of `houston estimate --dir --json`, under `summary`."""
        return {
            "summary": {
                "pairs": self.pairs,
                "detections": self.detections,
                "unreadable": self.unreadable,
                "scored": self.scored,
                "center_mm_median": _finite(self.center_mm_median),
                "normal_deg_median": _finite(self.normal_deg_median),
                "tip_mm_median": _finite(self.tip_mm_median),
            }
        }

    def line(self) -> str:
        """The last line of `houston estimate --dir`."""
        text = f"summary: needle found in {self.detections}/{self.pairs} pairs"
        if self.unreadable:
            text += f" ({self.unreadable} unreadable or refused)"
        if not self.scored:
            return text + "; no truth to score against"
        medians = NeedleErrors(self.center_mm_median, self.normal_deg_median, self.tip_mm_median)
        return text + f"; median errors against truth ({self.scored} pairs): {_error_text(medians)}"
