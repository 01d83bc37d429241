"""The click fit: a known circle projected into two synthetic rectified cameras, clicks sampled on
its projection with pixel noise; the circle of known radius fitted to them recovers the pose, the
one 3D arc drawn in both images (clicks in one window give the arc in the other), and clicks that
cannot fix a circle are refused."""

import numpy as np
import pytest

from houston.core.interfaces import CameraInfo
from houston.core.transforms import make_T, rot_x, rot_y, so3_exp
from houston.perception.click_circle import (
    ArcPose,
    ClickFitError,
    PixelClick,
    fit_clicks,
    projected_arc,
)

FX, BASELINE_M, RADIUS_M, ARC_RAD = 700.0, 0.063, 0.0125, 3 * np.pi / 4
NOISE_PX = 0.25


def _infos() -> tuple[CameraInfo, CameraInfo]:
    """A 320x240 window of each camera, the right one cut where a needle 20 cm away shows."""
    K = np.array([[FX, 0, 160.0], [0, FX, 120.0], [0, 0, 1]])
    K_r = K.copy()
    K_r[0, 2] += FX * BASELINE_M / 0.2
    P_r = np.column_stack([K_r, np.array([-FX * BASELINE_M, 0.0, 0.0])])
    return CameraInfo(320, 240, K, np.column_stack([K, np.zeros(3)]), "left"), CameraInfo(
        320, 240, K_r, P_r, "right"
    )


def _truth() -> ArcPose:
    T = make_T(rot_x(2.5) @ rot_y(0.3), np.array([0.002, -0.003, 0.2]))  # tilted, 20 cm away
    return ArcPose(T, RADIUS_M, ARC_RAD)


def _clicks(pose: ArcPose, images: tuple[str, ...], per_image: int, seed: int = 0) -> list[PixelClick]:
    rng = np.random.default_rng(seed)
    infos = _infos()
    out = []
    for image in images:
        uv = projected_arc(pose, infos[0 if image == "left" else 1], 200)
        picks = uv[np.linspace(5, 194, per_image).astype(int)] + rng.normal(0, NOISE_PX, (per_image, 2))
        out += [PixelClick(image, float(u), float(v)) for u, v in picks]
    return out


def _perturbed(pose: ArcPose, offset_m: float, angle_rad: float) -> ArcPose:
    T = pose.T_left_needle.copy()
    T[:3, :3] = so3_exp(np.array([0.6, -0.8, 0.0]) * angle_rad) @ T[:3, :3]
    T[:3, 3] += np.array([1.0, -1.0, 0.5]) / 1.5 * offset_m
    return ArcPose(T, pose.radius_m, pose.arc_rad)


def _errors(fitted: ArcPose, truth: ArcPose) -> tuple[float, float]:
    """Centre (mm) and normal (deg) errors."""
    A, B = fitted.T_left_needle, truth.T_left_needle
    centre = 1e3 * float(np.linalg.norm(A[:3, 3] - B[:3, 3]))
    return centre, float(np.degrees(np.arccos(np.clip(A[:3, 2] @ B[:3, 2], -1, 1))))


def _mean_gap_px(a: np.ndarray, b: np.ndarray) -> float:
    """Mean distance (px) from each point of polyline a to the nearest of b."""
    return float(np.mean(np.min(np.linalg.norm(a[:, None] - b[None], axis=2), axis=1)))


def test_clicks_in_both_windows_recover_the_circle_from_a_wrong_proposal():
    truth = _truth()
    clicks = _clicks(truth, ("left", "right"), 4)
    fit = fit_clicks(clicks, _infos(), RADIUS_M, ARC_RAD, _perturbed(truth, 0.003, np.radians(15)))
    centre_mm, normal_deg = _errors(fit.pose, truth)
    assert centre_mm < 0.6 and normal_deg < 2.0  # depth from a 0.25 px disparity noise: ~0.2 mm
    assert fit.used == len(clicks) and fit.rms_px < 2 * NOISE_PX
    for k, info in enumerate(_infos()):  # the same arc in both images, where the truth projects
        assert _mean_gap_px(projected_arc(fit.pose, info), projected_arc(truth, info, 400)) < 0.5, k
    assert fit.pose.arc(0.0008).radius_m == RADIUS_M


def test_with_no_proposal_the_clicks_alone_place_the_circle():
    truth = _truth()
    fit = fit_clicks(_clicks(truth, ("left", "right"), 4, seed=1), _infos(), RADIUS_M, ARC_RAD)
    centre_mm, normal_deg = _errors(fit.pose, truth)
    assert centre_mm < 0.5 and normal_deg < 3.0


def test_clicks_in_one_window_draw_the_arc_in_the_other_where_the_truth_is():
    truth = _truth()
    left_only = _clicks(truth, ("left",), 6, seed=2)
    start = _perturbed(truth, 0.002, np.radians(10))
    fit = fit_clicks(left_only, _infos(), RADIUS_M, ARC_RAD, start)
    right = _infos()[1]
    before = _mean_gap_px(projected_arc(start, right), projected_arc(truth, right, 400))
    after = _mean_gap_px(projected_arc(fit.pose, right), projected_arc(truth, right, 400))
    assert after < 1.5 and after < before / 3  # stereo-consistent: the right arc moved onto the truth


def test_one_click_moves_the_proposal_through_it():
    truth = _truth()
    start = _perturbed(truth, 0.002, 0.0)
    click = _clicks(truth, ("left",), 3)[1:2]
    fit = fit_clicks(click, _infos(), RADIUS_M, ARC_RAD, start)
    assert fit.residuals_px[0] < 0.5 and fit.used == 1


def test_clicks_that_cannot_fix_a_circle_are_refused():
    infos = _infos()
    truth = _truth()
    with pytest.raises(ClickFitError, match="no clicks"):
        fit_clicks([], infos, RADIUS_M, ARC_RAD, truth)
    with pytest.raises(ClickFitError, match="at least 3"):
        fit_clicks(_clicks(truth, ("left",), 2), infos, RADIUS_M, ARC_RAD)  # no proposal, two clicks
    same = [PixelClick("left", 100.0, 100.0)] * 3
    with pytest.raises(ClickFitError, match="apart"):
        fit_clicks(same, infos, RADIUS_M, ARC_RAD)
    with pytest.raises(ClickFitError, match="outside"):
        fit_clicks([PixelClick("right", 400.0, 10.0)], infos, RADIUS_M, ARC_RAD, truth)
    with pytest.raises(ClickFitError, match="image"):
        PixelClick("middle", 1.0, 1.0)
    with pytest.raises(ClickFitError, match="finite"):
        PixelClick("left", float("nan"), 1.0)
    assert PixelClick.from_json(PixelClick("left", 1.5, 2.0).to_json()) == PixelClick("left", 1.5, 2.0)
