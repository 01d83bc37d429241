"""`houston estimate`'s work on files: one snapshot folder's outcome, its problems on its line,
and the summary of a folder of them (the estimator is a stand-in; tests/server/runs/
test_snapshot.py runs the real one on a rendered snapshot)."""

import json

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.needle_state import NeedleState
from houston.core.transforms import make_T
from houston.core.windows import GRIPPER_WINDOW_PX
from houston.perception.evaluation import NeedleErrors
from houston.perception.pair_folder import (
    GRIPPER_FILE,
    LEFT_IMAGE,
    RIGHT_INFO,
    GripperFile,
    NeedleTruth,
    write_pair_folder,
)
from houston.server.datasets.pair_estimates import FolderSummary, PairEstimate, estimate_pair_folder
from houston.sim.pinhole import stereo_pair_from_config

RADIUS_M = 0.0125
T_LEFT_NEEDLE = make_T(p=np.array([0.0, 0.0, 0.2]))
# Where the stand-in estimator puts the needle: 2 mm off the truth along x.
OFFSET_M = np.array([0.002, 0.0, 0.0])


class FixedEstimator:
    """Reports the needle at the truth shifted by OFFSET_M; remembers what it was given."""

    def __init__(self):
        self.calls = []

    def estimate(self, left_rgb, right_rgb, left, right, radius_m, gripper=None):
        self.calls.append((left_rgb.shape, radius_m, gripper))
        self.infos = (left, right)
        center = T_LEFT_NEEDLE[:3, 3] + OFFSET_M
        tip = center + np.array([radius_m, 0.0, 0.0])
        return NeedleState(True, "", center, np.array([0.0, 0.0, -1.0]), tip, 30, 40, 0.5, left.frame_id)


def _snapshot(folder, truth=True, radius=True, camera_scale=0.1):
    left, right = stereo_pair_from_config(load_bench_config().with_camera_scale(camera_scale).stereo)
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (left.height, left.width, 3), dtype=np.uint8)
    gripper = GripperFile(
        np.array([0.0, 0.0, 0.21]),
        RADIUS_M if radius else None,
        "PSM1",
        left.info.frame_id,
        NeedleTruth.from_pose(T_LEFT_NEEDLE, RADIUS_M) if truth else None,
    )
    write_pair_folder(folder, image, image, left.info, right.info, gripper)
    return folder


def test_a_pair_is_scored_against_its_truth(tmp_path):
    estimator = FixedEstimator()
    result = estimate_pair_folder(_snapshot(tmp_path / "p"), estimator)
    assert estimator.calls[0][1] == RADIUS_M  # the radius of gripper.json
    np.testing.assert_allclose(estimator.calls[0][2], [0.0, 0.0, 0.21])  # its gripper: the tip hint
    assert result.errors is not None
    assert result.errors.center_mm == pytest.approx(2.0) and result.errors.normal_deg == pytest.approx(0.0)
    assert "against truth: centre 2.00 mm, normal 0.00 deg, tip 2.00 mm" in result.line()
    assert result.to_json()["errors"]["center_mm"] == pytest.approx(2.0)


def test_radius_overrides_and_pairs_without_truth_are_not_scored(tmp_path):
    estimator = FixedEstimator()
    result = estimate_pair_folder(_snapshot(tmp_path / "p", truth=False), estimator, radius_m=0.01)
    assert estimator.calls[0][1] == 0.01 and result.errors is None
    assert "against truth" not in result.line() and "errors" not in result.to_json()


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda d: (d / RIGHT_INFO).unlink(), "missing right.yaml"),
        (lambda d: (d / LEFT_IMAGE).write_bytes(b"not a png"), "cannot read image"),
        (lambda d: (d / GRIPPER_FILE).write_text("{oops"), "gripper.json: not a JSON file"),
    ],
)
def test_a_damaged_pair_is_its_problem_not_an_exception(tmp_path, damage, message):
    folder = _snapshot(tmp_path / "p")
    damage(folder)
    result = estimate_pair_folder(folder, FixedEstimator())
    assert result.state is None and message in result.problem
    assert result.line() == f"{folder}: error: {result.problem}"
    assert json.loads(json.dumps(result.to_json())) == {"pair": str(folder), "error": result.problem}


def test_a_pair_without_a_radius_asks_for_one(tmp_path):
    result = estimate_pair_folder(_snapshot(tmp_path / "p", radius=False), FixedEstimator())
    assert result.state is None and "pass --radius" in result.problem
    result = estimate_pair_folder(_snapshot(tmp_path / "p", radius=False), FixedEstimator(), 0.2)
    assert "--radius must be within" in result.problem


def test_the_summary_counts_and_takes_medians_of_the_scored():
    found = NeedleState(True, "", np.zeros(3), np.array([0.0, 0.0, 1.0]))
    results = [
        PairEstimate("a", found, NeedleErrors(1.0, 2.0, float("nan"))),
        PairEstimate("b", found, NeedleErrors(3.0, 4.0, 5.0)),
        PairEstimate("c", found),
        PairEstimate("d", NeedleState(False, "no needle pixels")),
        PairEstimate("e", None, problem="cannot read image"),
    ]
    summary = FolderSummary.of(results)
    assert (summary.pairs, summary.detections, summary.unreadable, summary.scored) == (5, 3, 1, 2)
    assert (summary.center_mm_median, summary.normal_deg_median, summary.tip_mm_median) == (2.0, 3.0, 5.0)
    assert summary.line() == (
        "summary: needle found in 3/5 pairs (1 unreadable or refused); median errors against truth "
        "(2 pairs): centre 2.00 mm, normal 3.00 deg, tip 5.00 mm"
    )
    assert json.loads(json.dumps(summary.to_json()))["summary"]["center_mm_median"] == 2.0
    empty = FolderSummary.of([PairEstimate("d", NeedleState(False, "none"))])
    assert empty.line().endswith("no truth to score against")
    assert empty.to_json()["summary"]["tip_mm_median"] is None  # JSON has no NaN


def test_a_known_gripper_narrows_the_search_to_its_windows(tmp_path):
    folder = _snapshot(tmp_path / "p", camera_scale=0.5)  # 640x360: larger than the window
    estimator = FixedEstimator()
    estimate_pair_folder(folder, estimator)
    assert estimator.calls[-1][0] == (GRIPPER_WINDOW_PX[1], GRIPPER_WINDOW_PX[0], 3)
    left, right = estimator.infos
    gripper = np.array([0.0, 0.0, 0.21])
    u, v = left.project(gripper)[0]  # the window's calibration still projects into the window
    assert 0 <= u < left.width and 0 <= v < left.height
    assert (left.width, left.height) == (right.width, right.height) == GRIPPER_WINDOW_PX
    estimate_pair_folder(folder, estimator, full_frame=True)
    assert estimator.calls[-1][0] == (360, 640, 3)
