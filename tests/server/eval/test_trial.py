"""Headless handover trials, scored from ground truth, and the `houston handover` command."""

import json

import numpy as np
import pytest

import houston.server.eval.trial as trial_module
from houston.control.grasp_policy import GraspPolicyConfig
from houston.control.methods import METHOD_NAMES, METHODS
from houston.control.read_listeners import ListenedCamera
from houston.core.errors import ConfigError
from houston.server.cli import main
from houston.server.eval.trial import run_trial
from houston.server.recordings.writer import TrialRecorder
from houston.sim.arm import sim_arms
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    yield w
    w.close()


@pytest.mark.slow
@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_runs_a_scored_trial(world, method):
    outcome = run_trial(world, 3, "PSM1", method, seed=3)
    assert outcome.method == method and outcome.config_id == 3
    assert outcome.success == (tuple(world.holders) == ("PSM2",))
    if not outcome.success:
        assert outcome.failure_mode in ("P", "X", "Y")
    assert outcome.sim_s_per_handover > 0
    assert any("close" in line for line in outcome.events) or outcome.failure_mode == "P"
    assert_scored_from_the_plan_and_the_close(outcome)


def assert_scored_from_the_plan_and_the_close(outcome):
    """Where the grasp was planned the miss is known; where the receiver closed, the
    correction still needed; a reachable wire with jaws that closed is X or Y, else P."""
    planned = any("approach" in line for line in outcome.events)
    closed = any(line.endswith("close") for line in outcome.events)
    assert (outcome.planned_miss_mm is not None) == planned
    if not outcome.success and outcome.failure_mode != "P":
        assert outcome.planned_miss_mm <= GraspPolicyConfig().max_correction_m * 1e3
        assert closed and outcome.correction_x_mm is not None and outcome.correction_y_mm is not None
        big_x = abs(outcome.correction_x_mm) >= abs(outcome.correction_y_mm)
        assert outcome.failure_mode == ("X" if big_x else "Y")


def test_unknown_method_is_refused(world):
    with pytest.raises(ConfigError, match="unknown method"):
        run_trial(world, 0, "PSM1", "magic")


@pytest.mark.slow
def test_handover_command_prints_json(capsys):
    assert main(["handover", "--config", "21", "--from", "right", "--method", "open_loop", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["giver"] == "PSM2" and result["method"] == "open_loop"
    assert set(result) >= {"success", "failure_mode", "handovers", "sim_s_per_handover"}
    assert set(result) >= {"correction_x_mm", "correction_y_mm", "planned_miss_mm"}


def test_the_command_line_offers_exactly_the_registered_methods():
    from typing import get_args

    from houston.server.cli import MethodName
    from houston.server.eval.evaluate import EvalConfig
    from houston.server.eval.report import METHOD_LABELS

    assert get_args(MethodName) == METHOD_NAMES == tuple(METHODS) == EvalConfig().methods
    assert METHOD_LABELS == {name: m.label for name, m in METHODS.items()}


@pytest.mark.slow
def test_phase_times_add_up_to_the_trial(world):
    outcome = run_trial(world, 20, "PSM2", "open_loop", seed=20)
    assert {"acquire", "position", "grasp"} <= set(outcome.phase_s)
    assert (
        sum(outcome.phase_s.values()) <= outcome.sim_s_per_handover * max(outcome.handovers, 1) + 0.005
    )  # phases rounded to ms
    assert_scored_from_the_plan_and_the_close(outcome)


class _Watcher:
    """A passive reader beside the controller, as a console or a bench's probe is: at every
    camera read it reads every arm's encoders and jaw (and nothing else)."""

    def __init__(self, world):
        self.arms = sim_arms(world)
        self.reads = 0

    def wrap(self, cameras):
        return {name: ListenedCamera(name, camera, self.on_read) for name, camera in cameras.items()}

    def on_read(self, name, camera, image):
        for arm in self.arms.values():
            arm.measured_jp(), arm.measured_cp(), arm.jaw_measured()
        self.reads += 1


def _run_and_pose(world, recorder=None, **kwargs):
    outcome = run_trial(world, recorder=recorder, **kwargs)
    poses = {name: world.T_world_tool_true(name) for name in world.arms}
    return outcome, poses, world.T_world_needle(), tuple(world.holders)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("config_id", "giver", "method"), [(5, "PSM1", "houston"), (12, "PSM2", "houston_verified")]
)
def test_a_trial_repeats_exactly_whoever_watches(world, monkeypatch, config_id, giver, method):
    """Recorded, unrecorded, or with a reader of every arm at every camera read: the same events
    at the same simulated instants, the same outcome and the same final poses, bit for bit (the
    encoders' noise is keyed to the instant, not to the number of reads)."""
    trial = dict(config_id=config_id, giver=giver, method_name=method, seed=17, repeat=2)
    plain = _run_and_pose(world, **trial)
    recorded = _run_and_pose(world, recorder=TrialRecorder(), **trial)
    watcher = _Watcher(world)
    rig = trial_module.sim_rig
    monkeypatch.setattr(trial_module, "sim_rig", lambda w, wrap=None: rig(w, watcher.wrap))
    watched = _run_and_pose(world, **trial)
    assert watcher.reads > 10
    log = plain[0].handover_log  # every handover tried, in order, the givers alternating
    assert len(log) == plain[0].handovers + (not plain[0].success)
    assert [e["giver"] for e in log] == [giver, "PSM2" if giver == "PSM1" else "PSM1"][: len(log)]
    assert [e["success"] for e in log] == [True] * plain[0].handovers + [False] * (not plain[0].success)
    assert all(e["arm_error_mm"] is not None and len(e["needed_at_approach_mm"]) == 2 for e in log)
    for other in (recorded, watched):
        assert other[0].events == plain[0].events
        assert other[0].to_json() == plain[0].to_json()
        for name, T in plain[1].items():
            np.testing.assert_array_equal(other[1][name], T)
        np.testing.assert_array_equal(other[2], plain[2])
        assert other[3] == plain[3]
