"""The joint correction's fit on synthetic errors with a known answer: an arm whose joints sit
off their encoders by a known smooth offset and backlash, a camera that sees the plate where
the joints really put it. The fit recovers the offset (the tool where the truth puts it, at
configurations no fit saw), the held-out error chooses the right degree, and every pose is held
out exactly once."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.errors import CalibrationError
from houston.core.joint_correction import ArmCorrection, feature_count
from houston.core.psm import PsmKinematics
from houston.core.transforms import make_T, so3_exp
from houston.perception.hand_eye import PoseObservation, base_in_camera
from houston.perception.joint_fit import (
    CorrectionFitConfig,
    JointPose,
    _folds,
    choose_correction,
    fit_correction,
)

KIN = PsmKinematics()
BENCH = load_bench_config(None)
TARGET = CharucoTarget()
CORNERS = TARGET.corners_target_m
T_CAMERA_BASE = base_in_camera(BENCH.stereo.T_world_camera, BENCH.arm("PSM1").T_world_base)
T_TOOL_TARGET = nominal_T_tool_target(TARGET)
HOME = np.array(BENCH.arm("PSM1").home_jp)
SPREAD = np.array([0.3, 0.3, 0.02, 0.8, 0.6, 0.6])


def _truth(rng: np.random.Generator) -> ArmCorrection:
    """A degree-2 offset of a cable's size: slopes of 4-20 mrad per unit of the normalised
    joints (0.5 mm for insertion), curvature a quarter of that, backlash half-bands as the
    simulator's (its constant is the base's, which no plate can tell apart)."""
    W = np.zeros((feature_count(2), 6))
    W[:6] = rng.normal(size=(6, 6)) * [0.004, 0.02, 0.0005, 0.02, 0.02, 0.02]
    W[6:27] = rng.normal(size=(21, 6)) * [0.001, 0.005, 0.0002, 0.005, 0.005, 0.005]
    W[27:] = np.diag([0.0006, 0.004, 0.00008, 0.018, 0.02, 0.02])
    return ArmCorrection(2, HOME, SPREAD / np.sqrt(3), W, np.eye(4), HOME[None, :], 100.0)


def _poses(
    truth: ArmCorrection, n: int, rng: np.random.Generator, eye_noise_m: float = 1e-4
) -> list[JointPose]:
    out = []
    for _ in range(n):
        q = HOME + rng.uniform(-1, 1, 6) * SPREAD
        d = rng.choice([-1.0, 1.0], 6)
        T = T_CAMERA_BASE @ KIN.forward(truth.true_joints(q, d)) @ T_TOOL_TARGET
        points = CORNERS @ T[:3, :3].T + T[:3, 3] + rng.normal(scale=eye_noise_m, size=CORNERS.shape)
        seen = PoseObservation(KIN.forward(q), np.arange(len(CORNERS)), points)
        out.append(JointPose(q, d, seen))
    return out


def _tool_errors_mm(fit, truth: ArmCorrection, poses: list[JointPose]) -> np.ndarray:
    """Where the fit puts the tool against where the truth does, mm, in the camera's frame."""
    corrected = fit.offsets(poses)
    out = []
    for pose, dq in zip(poses, corrected, strict=True):
        mine = fit.T_camera_base @ KIN.forward(pose.q_encoder + dq)
        real = T_CAMERA_BASE @ KIN.forward(truth.true_joints(pose.q_encoder, pose.direction))
        out.append(np.linalg.norm(mine[:3, 3] - real[:3, 3]))
    return 1e3 * np.array(out)


def _guess() -> np.ndarray:
    return make_T(so3_exp(np.array([0.01, -0.005, 0.0])), np.array([0.003, -0.002, 0.001])) @ T_CAMERA_BASE


def test_a_known_offset_is_recovered_where_no_pose_was_fitted():
    rng = np.random.default_rng(0)
    truth = _truth(rng)
    fit = fit_correction(_poses(truth, 80, rng), CORNERS, KIN, _guess(), T_TOOL_TARGET, 2, 1e-6)
    unseen = _poses(truth, 30, rng)
    errors = _tool_errors_mm(fit, truth, unseen)
    # Not to zero: the base fitted first (the grip held) takes the offset's mean over the poses,
    # which no rigid base reproduces exactly elsewhere.
    assert np.median(errors) < 1.0 and errors.max() < 2.5
    # The same poses with no correction at all are millimetres off.
    none = fit_correction(_poses(truth, 80, rng), CORNERS, KIN, _guess(), T_TOOL_TARGET, 0, 1e12)
    assert np.median(_tool_errors_mm(none, truth, unseen)) > 2.0


@pytest.mark.slow
def test_the_held_out_error_chooses_the_degree_of_the_truth_and_beats_no_correction():
    rng = np.random.default_rng(1)
    truth = _truth(rng)
    choice = choose_correction(
        _poses(truth, 45, rng),
        CORNERS,
        KIN,
        _guess(),
        T_TOOL_TARGET,
        CorrectionFitConfig(correction_degrees=(1, 2), correction_ridges=(1e-6,), correction_folds=3),
    )
    assert choice.degree == 2
    assert choice.candidates_mm[(2, 1e-6)] < choice.candidates_mm[(1, 1e-6)]
    assert choice.corrected.median_mm < 0.5 * choice.uncorrected.median_mm
    assert choice.corrected.median_mm < 0.5 * choice.bench.median_mm
    assert choice.corrected.T_camera_tool.shape == (45, 4, 4)


def test_every_pose_is_held_out_exactly_once():
    folds = _folds(23, 5, seed=3)
    held = np.concatenate(folds)
    assert sorted(held.tolist()) == list(range(23))
    assert max(len(f) for f in folds) - min(len(f) for f in folds) <= 1


def test_too_few_poses_for_the_folds_are_refused():
    rng = np.random.default_rng(2)
    with pytest.raises(CalibrationError, match="at least 10 needed"):
        choose_correction(
            _poses(_truth(rng), 8, rng),
            CORNERS,
            KIN,
            _guess(),
            T_TOOL_TARGET,
            CorrectionFitConfig(correction_folds=5),
        )


def test_with_the_base_held_the_base_stays_and_the_offset_is_still_recovered():
    rng = np.random.default_rng(4)
    truth = _truth(rng)
    fit = fit_correction(
        _poses(truth, 60, rng), CORNERS, KIN, T_CAMERA_BASE, T_TOOL_TARGET, 2, 1e-6, fit_base=False
    )
    np.testing.assert_array_equal(fit.T_camera_base, T_CAMERA_BASE)
    np.testing.assert_array_equal(fit.T_tool_target, T_TOOL_TARGET)
    assert np.median(_tool_errors_mm(fit, truth, _poses(truth, 20, rng))) < 1.0
