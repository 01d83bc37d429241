"""The stereo estimator on simulator renders: geometry on true masks, and with the network."""

import numpy as np
import pytest

from houston.core.interfaces import CameraInfo
from houston.perception.estimator import (
    EstimatorConfig,
    StereoNeedleEstimator,
    state_from_cloud,
    stereo_cloud,
)
from houston.perception.evaluation import needle_errors
from houston.sim.datagen import in_gripper_sample
from houston.sim.datagen_config import DatagenConfig
from houston.sim.world import SimWorld

CFG = DatagenConfig(window_width=256, window_height=192)


@pytest.fixture(scope="module")
def renders():
    world = SimWorld()
    out = [in_gripper_sample(world, np.random.default_rng([99, i]), CFG) for i in range(12)]
    world.close()
    return out


@pytest.mark.slow
def test_true_masks_give_the_needle_within_tolerance(renders):
    errs = []
    for _, _, mask_l, mask_r, entry in renders:
        info_l, info_r = CameraInfo.from_json(entry["left_info"]), CameraInfo.from_json(entry["right_info"])
        cloud = stereo_cloud(mask_l, mask_r, info_l, info_r, EstimatorConfig())
        state = state_from_cloud(
            cloud, entry["radius_m"], np.array(entry["gripper_left"]), EstimatorConfig(), "left"
        )
        if state.found:
            errs.append(needle_errors(state, np.array(entry["T_left_needle"]), entry["radius_m"]))
    assert len(errs) >= 8
    assert np.median([e.center_mm for e in errs]) < 1.5
    assert np.median([e.normal_deg for e in errs]) < 5
    assert np.median([e.tip_mm for e in errs]) < 3


def test_empty_images_give_no_needle_not_a_made_up_pose():
    estimator = StereoNeedleEstimator(lambda rgb: np.zeros(rgb.shape[:2], bool))
    info = CameraInfo.from_json(
        {
            "width": 64,
            "height": 48,
            "K": np.eye(3).tolist(),
            "P": [[700, 0, 32, 0], [0, 700, 24, 0], [0, 0, 1, 0]],
        }
    )
    info_r = CameraInfo.from_json(
        {
            "width": 64,
            "height": 48,
            "K": np.eye(3).tolist(),
            "P": [[700, 0, 32, -44.1], [0, 700, 24, 0], [0, 0, 1, 0]],
        }
    )
    state = estimator.estimate(
        np.zeros((48, 64, 3), np.uint8), np.zeros((48, 64, 3), np.uint8), info, info_r, 0.0125
    )
    assert not state.found and state.center is None and "no needle" in state.reason
    assert state.to_json()["found"] is False


def test_the_shipped_network_finds_the_needle(renders):
    from houston.perception.segnet import Segmenter

    estimator = StereoNeedleEstimator(Segmenter())
    errs = []
    for left, right, _, _, entry in renders:
        info_l, info_r = CameraInfo.from_json(entry["left_info"]), CameraInfo.from_json(entry["right_info"])
        state = estimator.estimate(
            left, right, info_l, info_r, entry["radius_m"], np.array(entry["gripper_left"])
        )
        if state.found:
            errs.append(needle_errors(state, np.array(entry["T_left_needle"]), entry["radius_m"]))
    assert len(errs) >= 6
    assert np.median([e.center_mm for e in errs]) < 3
