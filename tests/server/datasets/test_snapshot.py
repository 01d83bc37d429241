"""`houston snapshot --stereo`, read back by `houston estimate --dir`: the rendered pair, its
calibrations and gripper.json, and the needle found against the truth beside it."""

import json
import shutil

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.interfaces import stereo_baseline_m
from houston.perception.calibration_yaml import read_camera_info
from houston.perception.pair_folder import (
    GRIPPER_FILE,
    LEFT_IMAGE,
    LEFT_INFO,
    RIGHT_IMAGE,
    RIGHT_INFO,
    read_gripper_file,
)
from houston.server.cli import main
from houston.sim.pinhole import stereo_pair_from_config

# A reduced resolution keeps the render and the estimate to about a second each; at 0.75 of the
# bench's cameras the presented needle of configuration 0 still shows 31 inliers, ~1 mm off.
CAMERA_SCALE = 0.75
CONFIG = 0
CENTRE_TOLERANCE_MM = 3.0
# The needle sits in the giver's jaws: its centre is within a radius plus the jaw's length of
# the gripper's encoder position (m).
GRIPPER_REACH_M = 0.03


@pytest.fixture(scope="module")
def snapshot(tmp_path_factory):
    """One snapshot folder, as `houston snapshot --stereo` writes it."""
    out = tmp_path_factory.mktemp("snap") / "pair"
    args = ["snapshot", "--stereo", "--out", str(out), "--config", str(CONFIG)]
    assert main([*args, "--camera-scale", str(CAMERA_SCALE)]) == 0
    return out


def test_the_snapshot_holds_the_pair_its_calibration_and_the_gripper(snapshot):
    bench = load_bench_config().with_camera_scale(CAMERA_SCALE)
    left, right = stereo_pair_from_config(bench.stereo)
    info_l, info_r = read_camera_info(snapshot / LEFT_INFO), read_camera_info(snapshot / RIGHT_INFO)
    for info, model in ((info_l, left), (info_r, right)):
        assert (info.width, info.height) == (model.width, model.height)
        np.testing.assert_allclose(info.K, model.info.K)
        np.testing.assert_allclose(info.P, model.info.P)
    assert stereo_baseline_m(info_l, info_r) == pytest.approx(bench.stereo.baseline_m)
    for name in (LEFT_IMAGE, RIGHT_IMAGE):
        assert (snapshot / name).stat().st_size > 1000
    gripper = read_gripper_file(snapshot / GRIPPER_FILE)
    assert gripper.arm == "PSM1" and gripper.radius_m == pytest.approx(0.0125)
    assert gripper.truth is not None and gripper.gripper_m is not None
    assert np.linalg.norm(gripper.truth.center_m - gripper.gripper_m) < GRIPPER_REACH_M  # same frame


def test_estimate_dir_finds_the_needle_against_the_truth(snapshot, capsys):
    capsys.readouterr()
    assert main(["estimate", "--dir", str(snapshot), "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 2 and lines[0]["pair"] == str(snapshot)
    assert lines[0]["found"] is True
    assert lines[0]["errors"]["center_mm"] < CENTRE_TOLERANCE_MM
    assert lines[1]["summary"]["detections"] == 1 and lines[1]["summary"]["pairs"] == 1
    assert lines[1]["summary"]["center_mm_median"] == lines[0]["errors"]["center_mm"]


def test_estimate_dir_goes_on_past_a_swapped_pair_and_exits_2(snapshot, tmp_path, capsys):
    shutil.copytree(snapshot, tmp_path / "a_swapped")
    (tmp_path / "a_swapped" / LEFT_IMAGE).write_bytes((snapshot / RIGHT_IMAGE).read_bytes())
    (tmp_path / "a_swapped" / RIGHT_IMAGE).write_bytes((snapshot / LEFT_IMAGE).read_bytes())
    shutil.copytree(snapshot, tmp_path / "b_good")
    capsys.readouterr()
    assert main(["estimate", "--dir", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    out = captured.out.splitlines()
    assert len(out) == 3
    assert out[0].startswith(f"{tmp_path / 'a_swapped'}: error: the left and right images look swapped")
    assert out[1].startswith(f"{tmp_path / 'b_good'}: needle found") and "against truth: centre" in out[1]
    assert out[2].startswith("summary: needle found in 1/2 pairs (1 unreadable or refused)")
    err = captured.err.strip().splitlines()
    assert err == ["houston: error: 1 of 2 pairs not estimated: see their lines"]


def test_a_series_of_snapshots_alternates_the_giver_writes_truth_masks_and_resumes(tmp_path):
    import cv2

    from houston.perception.pair_folder import TRUTH_MASK_FILES, read_gripper_file
    from houston.server.datasets.snapshot import render_stereo_snapshots
    from houston.sim.world import SimWorld

    world = SimWorld(SimWorld().bench.with_camera_scale(0.25))
    folders = render_stereo_snapshots(world, tmp_path, 2, seed=5)
    assert [f.name for f in folders] == ["pair_0000", "pair_0001"]
    assert [read_gripper_file(f / "gripper.json").arm for f in folders] == ["PSM1", "PSM2"]
    for name in TRUTH_MASK_FILES:
        mask = cv2.imread(str(folders[0] / name), cv2.IMREAD_GRAYSCALE)
        assert mask.shape == (180, 320) and (mask == 255).any()
    written = (folders[1] / "left.png").stat().st_mtime_ns
    render_stereo_snapshots(world, tmp_path, 3, seed=5)  # the first two are kept
    assert (folders[1] / "left.png").stat().st_mtime_ns == written and (tmp_path / "pair_0002").is_dir()
    world.close()
