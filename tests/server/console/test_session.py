"""The console's headless core: actions on one control worker, status, stop, labelling."""

import time
from dataclasses import replace

import numpy as np
import pytest

from houston.core.errors import ConfigError, HoustonError
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.headless import HeadlessConsole
from houston.server.console.worker import Busy
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def world(gentle_sim_options):
    w = SimWorld(options=gentle_sim_options)
    yield w
    w.close()


@pytest.fixture
def session(world, tmp_path):
    notes = []
    s = HeadlessConsole(
        sim_rig(world),
        ConsoleConfig(method="open_loop", demos=tmp_path / "demos"),
        on_notify=lambda title, body: notes.append((title, body)),
    )
    s.notes = notes
    yield s
    s.close()


def _idle(session):
    assert session.worker.wait_idle(120)


@pytest.mark.slow
def test_reset_then_a_full_handover_updates_the_status(session, world):
    session.reset(15, seed=15, giver="PSM1")
    _idle(session)
    assert (session.status().config_id, session.status().giver) == (15, "PSM1")
    session.handover()
    _idle(session)
    status = session.status()
    assert status.handovers == 1 and status.giver == "PSM2" and tuple(world.holders) == ("PSM2",)
    assert session.seen.needle is not None and "stereo_left" in session.seen.images
    assert any("check" in line for line in session.seen.events)


def test_one_phase_at_a_time_and_busy_while_running(session):
    session.reset(5, seed=5)
    _idle(session)
    session.run_phase("acquire")
    with pytest.raises(Busy):
        session.run_phase("present")
    _idle(session)
    assert session.status().message.startswith("acquire: done")
    with pytest.raises(ConfigError, match="unknown phase"):
        session.run_phase("dance")


@pytest.mark.slow
def test_stop_halts_a_running_handover(session, world):
    session.reset(5, seed=5)
    _idle(session)
    session.handover(3)
    time.sleep(0.5)
    session.stop()
    _idle(session)
    assert "stopped" in session.seen.events[-1]
    q = {n: world.arms[n].motion.q.copy() for n in world.arms}
    world.step(120)
    for n in world.arms:
        np.testing.assert_allclose(world.arms[n].motion.q, q[n])
    session.run_phase("acquire")  # the next action runs again
    _idle(session)
    assert session.status().message.startswith("acquire")


def test_an_arrow_labels_the_receivers_crop_and_moves_it(session, world):
    session.reset(5, seed=5, giver="PSM1")
    _idle(session)
    before = world.arms["PSM2"].motion.goal.copy()
    session.label("x", -1)
    _idle(session)
    (entry,) = session.dataset.entries()
    assert (entry["arm"], entry["axis"], entry["label"]) == ("PSM2", "x", -1)
    assert session.label_counts()[("PSM2", "x")] == 1
    assert not np.allclose(world.arms["PSM2"].motion.goal, before)
    session.undo_label()
    _idle(session)
    assert session.dataset.entries() == []
    with pytest.raises(ConfigError, match="arrow"):
        session.label("z", 1)


def test_a_failing_action_becomes_a_notification(session):
    def broken(phase, giver):
        raise HoustonError("the arm is disabled")

    session.controller.phase = broken
    session.run_phase("acquire")
    _idle(session)
    assert session.notes == [("acquire failed", "the arm is disabled")]
    assert "failed" in session.status().message


def test_reset_needs_a_simulator(world, tmp_path):
    rig = replace(sim_rig(world), sim=None)
    s = HeadlessConsole(rig, ConsoleConfig(method="open_loop", demos=tmp_path))
    with pytest.raises(ConfigError, match="simulator"):
        s.reset(0)
    s.close()


def test_every_registered_method_can_be_picked(session):
    from houston.control.grasp_correction import OpenLoop
    from houston.control.grasp_policy import LearnedCorrection, SharedCorrection
    from houston.control.methods import METHOD_NAMES

    corrections = {"houston": LearnedCorrection, "open_loop": OpenLoop, "shared_xy": SharedCorrection}
    for name in METHOD_NAMES:
        session.set_method(name)
        _idle(session)
        assert session.status().method == name
        if name in corrections:
            assert isinstance(session.controller.correction, corrections[name])
    with pytest.raises(ConfigError, match="unknown method"):
        session.set_method("telepathy")


def test_a_tally_counts_outcomes_with_a_95_percent_interval():
    from houston.server.console.status import Tally
    from houston.server.console.tab_run import tally_markdown

    tally = Tally(4)
    assert tally_markdown(tally) == "0 of 4 trials done" and tally_markdown(None) == ""
    for label, ok in (("PSM1 0", True), ("PSM1 1", True), ("PSM1 2", False)):
        tally = tally.plus(label, ok)
    rate, lo, hi = tally.rate_with_interval()
    assert (tally.done, tally.successes) == (3, 2) and rate == pytest.approx(2 / 3)
    assert 0.09 < lo < 0.1 and 0.99 < hi < 1.0  # Clopper-Pearson for 2 of 3
    text = tally_markdown(tally)
    assert "**2/3**" in text and "3 of 4 done" in text and "PSM1 2 ✗" in text and "66.7%" in text


def test_control_button_says_who_holds_control():
    from houston.server.console.control_lock import TAKE_CONTROL, control_label

    assert control_label(None) == TAKE_CONTROL
    assert control_label(3) == "Release control (browser 3 holds it)"


@pytest.fixture(scope="module")
def exact_world():
    from houston.sim.cable_error import CableErrorConfig
    from houston.sim.world import SimOptions

    w = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    yield w
    w.close()


@pytest.fixture
def calibrating(exact_world, tmp_path):
    """A console on the exact world, reset, whose registration goes to tmp_path/registered.toml."""
    out = tmp_path / "registered.toml"
    session = HeadlessConsole(
        sim_rig(exact_world), ConsoleConfig(demos=tmp_path / "demos", registered_bench=out)
    )
    session.reset(0)
    _idle(session)
    yield session, out
    session.close()


@pytest.mark.slow
def test_calibrate_registers_an_arm_and_writes_the_bench_file(calibrating, exact_world):
    from houston.core.bench import load_bench_config
    from houston.core.transforms import inv_T

    session, out = calibrating
    session.calibrate("PSM1", "stereo", poses=6)
    _idle(session)
    progress = session.status().calibration
    assert progress is not None and progress.done == progress.planned == 6
    assert any("RMS corner residual" in line for line in progress.lines), session.status().message
    assert exact_world.plate is None  # taken away after
    registered = load_bench_config(out)
    # The pair stays where the bench file puts it; the arm moves where the pair saw it.
    seen = inv_T(registered.stereo.T_world_camera) @ registered.arm("PSM1").T_world_base
    truth = inv_T(exact_world.cameras["stereo_left"].T_world_camera) @ exact_world.arms["PSM1"].T_world_base
    assert np.linalg.norm(seen[:3, 3] - truth[:3, 3]) < 1e-3


def test_stop_halts_a_calibration_and_writes_nothing(calibrating, exact_world):
    session, out = calibrating
    session.calibrate("PSM1", "stereo", poses=6)
    deadline = time.monotonic() + 60
    while (session.status().calibration is None or session.status().calibration.done < 1) and (
        time.monotonic() < deadline
    ):
        time.sleep(0.01)
    session.stop()
    _idle(session)
    assert "stopped" in session.status().message and not out.exists()
    assert session.status().calibration.done < 6
    assert exact_world.plate is None
    with pytest.raises(ConfigError, match="calibrate"):
        session.calibrate("ECM")


@pytest.mark.slow
def test_train_then_use_these_weights_then_restore(world, tmp_path, tiny_demos):
    from houston.control.grasp_train_config import GraspTrainConfig

    config = ConsoleConfig(
        demos=tiny_demos("PSM2"),
        trained_grasp=tmp_path / "grasp",
        training=GraspTrainConfig(members=2, epochs=1, threads=1),
    )
    session = HeadlessConsole(sim_rig(world), config)
    try:
        with pytest.raises(ConfigError, match="Train first"):
            session.use_weights()
        with pytest.raises(ConfigError, match="no earlier"):
            session.restore_weights()
        session.reset(0, giver="PSM1")  # PSM2 receives: its policies are trained
        _idle(session)
        session.train()
        _idle(session)
        progress = session.status().training
        assert progress is not None and progress.result is not None, session.status().message
        folder = progress.result.folder
        assert progress.done == progress.total and session.weights.grasp is None  # not in use yet
        before = session.controller
        session.use_weights()
        _idle(session)
        assert session.weights.grasp == folder and session.status().grasp_weights == str(folder)
        assert session.controller is not before  # the handover controller rebuilt on the new policies
        session.restore_weights()
        _idle(session)
        assert session.weights.grasp is None and session.status().grasp_weights == "shipped"
    finally:
        session.close()


def test_train_with_too_few_labels_says_why_and_leaves_no_progress_line_running(session):
    session.train()
    _idle(session)
    status = session.status()
    reason = "PSM2's pi_x has 0 labelled crops and Train needs 10: label 10 more along x"
    assert status.last_job.startswith(f"train: failed: {reason}"), status.last_job
    assert status.training is not None and status.training.ended.startswith(f"failed: {reason}")
    assert session.notes and session.notes[-1][0] == "train failed" and reason in session.notes[-1][1]
