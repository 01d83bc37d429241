"""Cable-driven error model: bounded bias, hysteresis, noise; fixed per robot, varies per trial."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.errors import ConfigError
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.sim.cable_error import CableErrorConfig, CableErrorModel

Q = np.array([0.55, 0.05, 0.135, 0.3, -0.2, 0.1])


def test_disabled_model_is_exact():
    model = CableErrorModel(CableErrorConfig().scaled(0.0), 0, 0)
    np.testing.assert_array_equal(model.true_joints(Q), Q)
    np.testing.assert_array_equal(model.measured(Q, 5), Q)


def test_bias_is_bounded_and_fixed_per_robot():
    cfg = CableErrorConfig()
    a, b = CableErrorModel(cfg, 0, trial_seed=1), CableErrorModel(cfg, 0, trial_seed=2)
    other_arm = CableErrorModel(cfg, 1, trial_seed=1)
    rng = np.random.default_rng(0)
    for _ in range(100):
        q = Q + rng.normal(size=6) * 0.3
        bias = a.bias(q)
        assert np.all(np.abs(bias) <= np.array(cfg.bias_amplitude) + 1e-12)
        np.testing.assert_array_equal(bias, b.bias(q))
    assert not np.allclose(a.bias(Q), other_arm.bias(Q))


def test_bias_depends_on_configuration():
    model = CableErrorModel(CableErrorConfig(), 0, 0)
    assert np.linalg.norm(model.bias(Q) - model.bias(Q + 0.5)) > 1e-3


def test_backlash_makes_the_true_position_depend_on_the_approach_direction():
    cfg = CableErrorConfig()
    width = np.array(cfg.backlash_width)
    model = CableErrorModel(cfg, 0, 0)
    model.reset(Q - 0.1)
    from_below = model.true_joints(Q)
    model.reset(Q + 0.1)
    from_above = model.true_joints(Q)
    np.testing.assert_allclose(from_above - from_below, width, atol=1e-12)


def test_small_reversal_inside_the_band_does_not_move_the_tool():
    cfg = CableErrorConfig()
    model = CableErrorModel(cfg, 0, 0)
    model.reset(Q - 0.1)
    model.true_joints(Q)
    wiggle = Q.copy()
    wiggle[0] -= cfg.backlash_width[0] / 4
    before = model.true_joints(Q) - model.bias(Q)
    after = model.true_joints(wiggle) - model.bias(wiggle)
    assert after[0] == pytest.approx(before[0])


def test_measured_noise_has_the_configured_spread():
    cfg = CableErrorConfig()
    model = CableErrorModel(cfg, 0, 3)
    samples = np.array([model.measured(Q, step) for step in range(4000)]) - Q
    np.testing.assert_allclose(samples.std(axis=0), cfg.encoder_noise_std, rtol=0.1)


def test_measured_noise_is_keyed_to_the_instant_not_to_the_number_of_reads():
    cfg = CableErrorConfig()
    watched, unwatched = CableErrorModel(cfg, 0, 3), CableErrorModel(cfg, 0, 3)
    for step in range(50):
        for _ in range(step % 4):  # a passive reader's extra reads, some instants more than others
            watched.measured(Q, step)
        np.testing.assert_array_equal(watched.measured(Q, step), unwatched.measured(Q, step))
    assert not np.array_equal(watched.measured(Q, 1), watched.measured(Q, 2))
    other_trial = CableErrorModel(cfg, 0, 4)
    assert not np.array_equal(other_trial.measured(Q, 1), watched.measured(Q, 1))


def test_tool_tip_error_is_a_few_mm_and_degrees():
    kin = PsmKinematics()
    rng = np.random.default_rng(1)
    pos, ang = [], []
    for trial in range(100):
        model = CableErrorModel(CableErrorConfig(), trial % 2, trial)
        q = Q + rng.uniform(-1, 1, 6) * np.array([0.3, 0.3, 0.02, 1.5, 0.8, 0.8])
        model.reset(q)
        T0, T1 = kin.forward(q), kin.forward(model.true_joints(q))
        pos.append(np.linalg.norm(T0[:3, 3] - T1[:3, 3]))
        ang.append(np.arccos(np.clip((np.trace(T0[:3, :3].T @ T1[:3, :3]) - 1) / 2, -1, 1)))
    assert 1e-3 < np.median(pos) < 5e-3
    assert np.deg2rad(1) < np.median(ang) < np.deg2rad(6)


def test_bad_config_names_the_field():
    with pytest.raises(ConfigError, match=r"cable_error\.backlash_width"):
        CableErrorConfig(backlash_width=(1.0, -1.0, 0, 0, 0, 0))


def test_at_the_handover_grasp_the_error_runs_mostly_along_world_y():
    # The calibration's shape (docs/calibration.md): the real dVRK's open-loop grasps missed
    # along y, so at the receiver's grasp the outer pitch (world y) dominates.
    bench = load_bench_config()
    kin = PsmKinematics()
    errors = []
    for index, mount in enumerate(bench.arms):
        q = np.array([0.865, 0.038, 0.172, 0.728, 0.645, -0.624])  # a receiver's grasp pose
        for trial in range(200):
            model = CableErrorModel(CableErrorConfig(), index, trial)
            q_enc = q + np.random.default_rng(trial).uniform(-0.05, 0.05, 6) * np.array([1, 1, 0.1, 1, 1, 1])
            model.reset(q_enc)
            T0 = mount.T_world_base @ kin.forward(q_enc)
            T1 = mount.T_world_base @ kin.forward(model.true_joints(q_enc))
            errors.append(np.abs(LND_JAW.grip_point(T1) - LND_JAW.grip_point(T0)))
    median = np.median(np.array(errors), axis=0)
    assert median[1] > 1.5 * median[0] and median[1] > 1.5 * median[2]
