"""The stereo snapshot folder: camera_info and gripper.json written and read back, its damage
named in one line, and which folders hold a snapshot."""

import json

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import HoustonError
from houston.core.interfaces import stereo_baseline_m
from houston.core.transforms import make_T, so3_exp
from houston.perception.calibration_yaml import read_camera_info
from houston.perception.pair_folder import (
    GRIPPER_FILE,
    LEFT_INFO,
    PAIR_FILES,
    RIGHT_INFO,
    TRUTH_NOTE,
    GripperFile,
    NeedleTruth,
    pair_folders,
    read_gripper_file,
    write_pair_folder,
)
from houston.sim.pinhole import stereo_pair_from_config

RADIUS_M = 0.0125


def _truth() -> NeedleTruth:
    T = make_T(so3_exp(np.array([0.3, -1.1, 0.4])), np.array([0.01, -0.02, 0.21]))
    return NeedleTruth.from_pose(T, RADIUS_M)


@pytest.fixture
def written(tmp_path):
    """A snapshot of the bench's stereo cameras (at a tenth of their size) with grey images."""
    left, right = stereo_pair_from_config(load_bench_config().with_camera_scale(0.1).stereo)
    grey = np.full((left.height, left.width, 3), 128, np.uint8)
    gripper = GripperFile(np.array([0.001, -0.002, 0.2]), RADIUS_M, "PSM1", left.info.frame_id, _truth())
    paths = write_pair_folder(tmp_path / "pair", grey, grey, left.info, right.info, gripper)
    return tmp_path / "pair", paths, left, right, gripper


def test_the_camera_info_read_back_is_the_camera_model(written):
    folder, paths, left, right, _ = written
    assert sorted(p.name for p in paths) == sorted((*PAIR_FILES, GRIPPER_FILE))
    info_l, info_r = read_camera_info(folder / LEFT_INFO), read_camera_info(folder / RIGHT_INFO)
    for info, model in ((info_l, left), (info_r, right)):
        assert (info.width, info.height) == (model.width, model.height)
        np.testing.assert_allclose(info.K, model.info.K)
        np.testing.assert_allclose(info.P, model.info.P)
    assert stereo_baseline_m(info_l, info_r) == pytest.approx(load_bench_config().stereo.baseline_m)


def test_gripper_json_reads_back_with_its_truth(written):
    folder, _, _, _, gripper = written
    data = json.loads((folder / GRIPPER_FILE).read_text())
    assert data["truth"]["note"] == TRUTH_NOTE  # marked as ground truth, for scoring only
    back = read_gripper_file(folder / GRIPPER_FILE)
    assert back.gripper_m is not None and back.truth is not None
    np.testing.assert_allclose(back.gripper_m, gripper.gripper_m)
    assert back.radius_m == RADIUS_M and back.arm == "PSM1" and back.frame_id == "stereo_left_optical"
    T_true = make_T(so3_exp(np.array([0.3, -1.1, 0.4])), np.array([0.01, -0.02, 0.21]))
    np.testing.assert_allclose(back.truth.T_left_needle(), T_true, atol=1e-5)  # 0.1 um rounding


def test_gripper_json_without_truth_or_gripper(tmp_path):
    path = tmp_path / GRIPPER_FILE
    path.write_text(json.dumps({"radius_m": 0.01}))
    back = read_gripper_file(path)
    assert back.gripper_m is None and back.truth is None and back.radius_m == 0.01


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{oops", "not a JSON file"),
        ("[1, 2]", "expected a JSON object"),
        ('{"gripper_m": [1, 2]}', "gripper_m must be three finite numbers"),
        ('{"gripper_m": ["a", 1, 2]}', "gripper_m must be three numbers"),
        ('{"radius_m": -1}', "radius_m must be a positive number"),
        ('{"truth": {"center_m": [0, 0, 0]}}', "truth must hold center_m, normal, tip_m and radius_m"),
        (
            '{"truth": {"center_m": [0, 0, 0], "normal": [0, 0, 2], "tip_m": [0, 0, 0], "radius_m": 0.01}}',
            "truth.normal must be a unit vector",
        ),
    ],
)
def test_a_damaged_gripper_json_is_one_line_naming_it(tmp_path, content, message):
    path = tmp_path / GRIPPER_FILE
    path.write_text(content)
    with pytest.raises(HoustonError, match=message) as error:
        read_gripper_file(path)
    assert str(path) in str(error.value) and "\n" not in str(error.value)


def test_pair_folders_are_the_folder_itself_or_its_subfolders_in_order(tmp_path):
    for name in ("b", "a", "c"):
        (tmp_path / name).mkdir()
    (tmp_path / "b" / LEFT_INFO).write_text("")
    (tmp_path / "a" / "left.png").write_text("")
    assert pair_folders(tmp_path) == [tmp_path / "a", tmp_path / "b"]  # c holds none of the files
    assert pair_folders(tmp_path / "b") == [tmp_path / "b"]
    with pytest.raises(HoustonError, match="holds no stereo snapshot"):
        pair_folders(tmp_path / "c")
    with pytest.raises(HoustonError, match="does not exist"):
        pair_folders(tmp_path / "missing")
