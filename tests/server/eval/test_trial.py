"""Headless handover trials, scored from ground truth, and the `houston handover` command."""

import json

import pytest

from houston.control.grasp_policy import GraspPolicyConfig
from houston.control.methods import METHOD_NAMES, METHODS
from houston.core.errors import ConfigError
from houston.server.cli import main
from houston.server.eval.trial import run_trial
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
