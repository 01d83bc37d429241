"""Camera-to-robot calibration error: the camera interface reports the calibrated pose, the
simulator renders from the true one, and perception then errs along the viewing axis."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.sim.calibration_error import CameraCalibrationError
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimOptions, SimWorld


def test_the_offset_is_fixed_per_setup_and_largest_along_the_viewing_axis():
    error = CameraCalibrationError(along_axis_m=0.004, across_axis_m=0.001)
    np.testing.assert_array_equal(error.T_calibrated_true(0), error.T_calibrated_true(0))
    offsets = np.array(
        [CameraCalibrationError(0.004, 0.001, setup_seed=s).T_calibrated_true(0)[:3, 3] for s in range(400)]
    )
    std = offsets.std(axis=0)
    assert std[2] == pytest.approx(0.004, rel=0.15) and np.all(std[:2] < 0.0015)
    np.testing.assert_array_equal(CameraCalibrationError(0.0, 0.0, 0.0).T_calibrated_true(0), np.eye(4))
    default = CameraCalibrationError().T_calibrated_true(0)[:3, 3]
    assert 0 < np.linalg.norm(default) < 0.005  # the bench's calibration is off by a few mm


def test_a_negative_error_is_refused():
    with pytest.raises(ConfigError, match="along_axis_m"):
        CameraCalibrationError(along_axis_m=-1.0)


@pytest.mark.slow
def test_the_interface_reports_the_calibrated_pose_while_the_render_moves():
    exact, off = SimWorld(), SimWorld(options=SimOptions(camera_calibration=CameraCalibrationError(0.005)))
    try:
        for world in (exact, off):
            world.reset(3, seed=3)
        for name in ("stereo_left", "stereo_right", "overhead"):
            np.testing.assert_array_equal(
                SimCamera(off, name).T_world_camera, SimCamera(exact, name).T_world_camera
            )
        true_l, true_r = off.cameras["stereo_left"].T_world_camera, off.cameras["stereo_right"].T_world_camera
        calibrated = exact.cameras["stereo_left"].T_world_camera
        moved = np.linalg.norm(true_l[:3, 3] - calibrated[:3, 3])
        assert 0 < moved < 0.03
        # the pair moves as one rig: the baseline is unchanged
        np.testing.assert_allclose(
            np.linalg.inv(true_l) @ true_r,
            np.linalg.inv(calibrated) @ exact.cameras["stereo_right"].T_world_camera,
            atol=1e-12,
        )
        assert np.any(SimCamera(off, "stereo_left").read().rgb != SimCamera(exact, "stereo_left").read().rgb)
    finally:
        exact.close()
        off.close()
