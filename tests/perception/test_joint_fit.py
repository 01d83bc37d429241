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
from houston.core.joint_correction import ArmCorrection, monomial_powers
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
    """A degree-2 offset of a cable's size: 0.005-0.03 rad constant, slopes and curvature a
    few mrad per unit, backlash half-bands as the simulator's."""
    rows = len(monomial_powers(2)) + 6
    W = np.zeros((rows, 6))
    W[0] = [0.005, 0.01, 0.001, 0.03, 0.03, 0.02]
    W[1:7] = rng.normal(size=(6, 6)) * [0.004, 0.02, 0.0005, 0.02, 0.02, 0.02]
    W[7:28] = rng.normal(size=(21, 6)) * [0.001, 0.005, 0.0002, 0.005, 0.005, 0.005]
    W[28:] = np.diag([0.0006, 0.004, 0.00008, 0.018, 0.02, 0.02])
    return ArmCorrection(2, HOME, SPREAD / np.sqrt(3), W, np.eye(4))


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
    assert np.median(errors) < 0.3 and errors.max() < 1.0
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
        CorrectionFitConfig(degrees=(1, 2), ridges=(1e-6,), folds=3),
    )
    assert choice.degree == 2
    assert choice.candidates_mm[(2, 1e-6)] < choice.candidates_mm[(1, 1e-6)]
    corrected = np.median(np.linalg.norm(choice.corrected_m, axis=1))
    assert corrected < 0.5 * np.median(np.linalg.norm(choice.uncorrected_m, axis=1))
    assert corrected < 0.5 * np.median(np.linalg.norm(choice.bench_m, axis=1))


def test_every_pose_is_held_out_exactly_once():
    folds = _folds(23, 5, seed=3)
    held = np.concatenate(folds)
    assert sorted(held.tolist()) == list(range(23))
    assert max(len(f) for f in folds) - min(len(f) for f in folds) <= 1


def test_too_few_poses_for_the_folds_are_refused():
    rng = np.random.default_rng(2)
    with pytest.raises(CalibrationError, match="at least 10 needed"):
        choose_correction(
            _poses(_truth(rng), 8, rng), CORNERS, KIN, _guess(), T_TOOL_TARGET, CorrectionFitConfig(folds=5)
        )
