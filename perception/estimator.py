"""The stereo needle estimator: masks -> row peaks -> triangulation -> RANSAC circle -> state."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from houston.core.errors import ConfigError
from houston.core.interfaces import CameraInfo
from houston.core.needle_state import MIN_INLIERS, NeedleState
from houston.perception.mask_cleanup import drop_small_components
from houston.perception.peaks import row_peaks
from houston.perception.ransac import CircleFit, RansacConfig, fit_circle
from houston.perception.triangulate import match_rows, triangulate

__all__ = ["EstimatorConfig", "StereoNeedleEstimator", "arc_coverage_rad", "state_from_cloud", "stereo_cloud"]

# Needle regions of fewer pixels are dropped as speckle before the row peaks
# (`houston.perception.mask_cleanup`); chosen on houston bench perception's empty scenes.
MIN_COMPONENT_PX = 12

Segmenter = Callable[[np.ndarray], np.ndarray]  # RGB (H, W, 3) uint8 -> mask (H, W) bool


@dataclass(frozen=True)
class EstimatorConfig:
    """RANSAC settings, plausible depths (m), the needle's arc (rad) for the confidence, and the
    smallest needle region kept (px, >= 0; smaller ones are speckle). Below
    `MIN_INLIERS` inliers (the paper's n_thresh = 20, one rule for the estimator and the
    controller) no needle is reported."""

    ransac: RansacConfig = field(default_factory=RansacConfig)
    min_depth_m: float = 0.05
    max_depth_m: float = 1.0
    arc_rad: float = 2 * np.pi * 3 / 8
    min_component_px: int = MIN_COMPONENT_PX

    def __post_init__(self) -> None:
        if self.min_component_px < 0:
            raise ConfigError(f"estimator: min_component_px must be >= 0, got {self.min_component_px}")


def arc_coverage_rad(points: np.ndarray, fit: CircleFit) -> float:
    """Angle (rad) of the circle that the inlier points span."""
    pts = points[fit.inliers] - fit.center
    if len(pts) < 2:
        return 0.0
    a = np.cross(fit.normal, [1.0, 0.0, 0.0] if abs(fit.normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(fit.normal, a)
    angles = np.sort(np.arctan2(pts @ b, pts @ a))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * np.pi]))
    return float(2 * np.pi - gaps.max())


def state_from_cloud(
    cloud: np.ndarray, radius_m: float, gripper: np.ndarray | None, cfg: EstimatorConfig, frame_id: str
) -> NeedleState:
    """Fit the needle to a point cloud (N, 3); the tip is the inlier furthest from `gripper`."""
    if len(cloud) < 3:
        return NeedleState(
            False, f"too few stereo points ({len(cloud)})", points=len(cloud), frame_id=frame_id, cloud=cloud
        )
    fit = fit_circle(cloud, radius_m, cfg.ransac)
    if fit is None or fit.n_inliers < MIN_INLIERS:
        n = 0 if fit is None else fit.n_inliers
        return NeedleState(
            False,
            f"{n} RANSAC inliers, fewer than {MIN_INLIERS}",
            inliers=n,
            points=len(cloud),
            frame_id=frame_id,
            cloud=cloud,
            inlier_mask=np.zeros(len(cloud), bool) if fit is None else fit.inliers,
        )
    normal = fit.normal if fit.normal @ fit.center < 0 else -fit.normal
    tip = None
    if gripper is not None:
        inlier_pts = cloud[fit.inliers]
        tip = inlier_pts[int(np.argmax(np.linalg.norm(inlier_pts - gripper, axis=1)))]
    coverage = min(1.0, arc_coverage_rad(cloud, fit) / cfg.arc_rad)
    confidence = coverage * fit.n_inliers / len(cloud)
    return NeedleState(
        True,
        "",
        fit.center,
        normal,
        tip,
        fit.n_inliers,
        len(cloud),
        float(confidence),
        frame_id,
        cloud,
        fit.inliers,
    )


def stereo_cloud(
    mask_left: np.ndarray, mask_right: np.ndarray, left: CameraInfo, right: CameraInfo, cfg: EstimatorConfig
) -> np.ndarray:
    """Triangulated row peaks (N, 3) of two masks, left optical frame."""
    uv_l, uv_r = match_rows(
        row_peaks(mask_left), row_peaks(mask_right), left, right, cfg.min_depth_m, cfg.max_depth_m
    )
    return triangulate(uv_l, uv_r, left, right)


class StereoNeedleEstimator:
    """Needle state from a rectified stereo RGB pair, through a segmentation function."""

    def __init__(self, segment: Segmenter, config: EstimatorConfig | None = None) -> None:
        self.segment = segment
        self.config = config or EstimatorConfig()
        self.last_timings_ms: dict[str, float] = {}
        # The cleaned masks (left, right) of the last estimate: what a labeller is proposed.
        self.last_masks: tuple[np.ndarray, np.ndarray] | None = None

    def estimate(
        self,
        left_rgb: np.ndarray,
        right_rgb: np.ndarray,
        left: CameraInfo,
        right: CameraInfo,
        radius_m: float,
        gripper: np.ndarray | None = None,
    ) -> NeedleState:
        """State in the left optical frame; `gripper` (3,) in that frame picks the tip."""
        t0 = time.perf_counter()
        pair = getattr(self.segment, "pair", None)
        mask_l, mask_r = (
            pair(left_rgb, right_rgb) if pair else (self.segment(left_rgb), self.segment(right_rgb))
        )
        mask_l = drop_small_components(mask_l, self.config.min_component_px)
        mask_r = drop_small_components(mask_r, self.config.min_component_px)
        self.last_masks = (mask_l, mask_r)
        t1 = t2 = t3 = time.perf_counter()
        if not mask_l.any() or not mask_r.any():
            state = NeedleState(False, "no needle pixels in the segmentation", frame_id=left.frame_id)
        else:
            cloud = stereo_cloud(mask_l, mask_r, left, right, self.config)
            t2 = time.perf_counter()
            state = state_from_cloud(cloud, radius_m, gripper, self.config, left.frame_id)
            t3 = time.perf_counter()
        self.last_timings_ms = {
            "segmentation": (t1 - t0) * 1e3,
            "peaks+triangulation": (t2 - t1) * 1e3,
            "ransac": (t3 - t2) * 1e3,
            "total": (t3 - t0) * 1e3,
        }
        return state
