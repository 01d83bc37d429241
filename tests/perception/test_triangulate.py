"""Stereo triangulation agrees with cv2.triangulatePoints; row peaks sit on the wire."""

import cv2
import numpy as np
import pytest

from houston.core.errors import CalibrationError
from houston.core.interfaces import CameraInfo
from houston.perception.peaks import row_peaks
from houston.perception.triangulate import match_rows, triangulate


def pair(cx_right=639.5, baseline=0.063, f=700.0):
    K = np.array([[f, 0, 639.5], [0, f, 359.5], [0, 0, 1]])
    Kr = K.copy()
    Kr[0, 2] = cx_right
    left = CameraInfo(1280, 720, K, np.hstack([K, np.zeros((3, 1))]), "left")
    right = CameraInfo(1280, 720, Kr, np.hstack([Kr, [[-f * baseline], [0], [0]]]), "right")
    return left, right


@pytest.mark.parametrize("cx_right", [639.5, 580.0])
def test_triangulation_agrees_with_opencv(cx_right):
    left, right = pair(cx_right)
    rng = np.random.default_rng(0)
    X = np.column_stack(
        [rng.uniform(-0.05, 0.05, 50), rng.uniform(-0.05, 0.05, 50), rng.uniform(0.15, 0.4, 50)]
    )
    Xh = np.hstack([X, np.ones((50, 1))])
    uv_l = (left.P @ Xh.T).T
    uv_l = uv_l[:, :2] / uv_l[:, 2:]
    uv_r = (right.P @ Xh.T).T
    uv_r = uv_r[:, :2] / uv_r[:, 2:]
    ours = triangulate(uv_l, uv_r, left, right)
    cv = cv2.triangulatePoints(left.P, right.P, uv_l.T, uv_r.T)
    np.testing.assert_allclose(ours, (cv[:3] / cv[3]).T, atol=1e-9)
    np.testing.assert_allclose(ours, X, atol=1e-9)


def test_matches_only_same_rows_within_depth_bounds():
    left, right = pair()
    peaks_l = np.array([[700.0, 100.0], [710.0, 101.0]])
    peaks_r = np.array([[600.0, 100.0], [705.0, 100.0], [600.0, 102.0]])
    uv_l, uv_r = match_rows(peaks_l, peaks_r, left, right, 0.05, 1.0)
    assert uv_l.tolist() == [[700.0, 100.0]] and uv_r.tolist() == [[600.0, 100.0]]


def test_calibration_without_baseline_is_refused():
    left, _ = pair()
    with pytest.raises(CalibrationError, match="baseline"):
        triangulate(np.zeros((1, 2)), np.zeros((1, 2)), left, left)


def test_row_peaks_are_centred_in_each_run():
    mask = np.zeros((10, 30), dtype=bool)
    mask[2, 5:8] = True  # run of 3 px: peak at 6
    mask[2, 20:24] = True  # run of 4 px: plateau mean 21.5
    mask[5:9, 10:14] = True
    peaks = row_peaks(mask)
    row2 = sorted(u for u, v in peaks if v == 2)
    assert row2 == [6.0, 21.5]
    assert all(u == 11.5 for u, v in peaks if 5 <= v <= 8)
    assert len(row_peaks(np.zeros((4, 4), bool))) == 0
