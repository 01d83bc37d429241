"""ROS camera_info YAML round trip and clear errors."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import CalibrationError
from houston.perception.calibration_yaml import read_camera_info, write_camera_info
from houston.sim.pinhole import stereo_pair_from_config


def test_round_trip(tmp_path):
    _, right = stereo_pair_from_config(load_bench_config().stereo)
    write_camera_info(right.info, tmp_path / "right.yaml")
    info = read_camera_info(tmp_path / "right.yaml")
    np.testing.assert_allclose(info.P, right.info.P)
    assert (info.width, info.height) == (1280, 720)
    assert info.baseline_m == pytest.approx(0.063)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("image_width: 10\n", "image_height"),
        ("image_width: 10\nimage_height: 5\ncamera_matrix: {data: [1, 2]}\n", "camera_matrix must hold 9"),
        ("[1, 2", "not valid YAML"),
    ],
)
def test_bad_files_name_the_problem(tmp_path, text, message):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError, match=message):
        read_camera_info(path)
    with pytest.raises(CalibrationError, match="cannot read"):
        read_camera_info(tmp_path / "missing.yaml")


# A camera_info with every field read but distortion_coefficients (4x3 px).
UNDISTORTED = (
    "image_width: 4\nimage_height: 3\ncamera_matrix: {data: [1, 0, 2, 0, 1, 1, 0, 0, 1]}\n"
    "projection_matrix: {data: [1, 0, 2, 0, 0, 1, 1, 0, 0, 0, 1, 0]}\n"
)


@pytest.mark.parametrize(
    ("distortion", "message"),
    [
        ("5", "non-numeric distortion_coefficients.data"),
        ("{data: [a, b]}", "non-numeric distortion_coefficients.data"),
        ("{data: [[1, 2], [3]]}", "non-numeric distortion_coefficients.data"),
        ("{data: [.nan, 0, 0, 0, 0]}", "distortion_coefficients must be finite"),
    ],
)
def test_damaged_distortion_is_a_calibration_error(tmp_path, distortion, message):
    path = tmp_path / "c.yaml"
    path.write_text(f"{UNDISTORTED}distortion_coefficients: {distortion}\n")
    with pytest.raises(CalibrationError, match=message):
        read_camera_info(path)


def test_a_calibration_without_distortion_reads_as_undistorted(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(UNDISTORTED)
    np.testing.assert_array_equal(read_camera_info(path).D, np.zeros(5))
