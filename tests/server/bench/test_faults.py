"""The fault suite's cases, small: each must hold (`houston bench faults` runs them at full size)."""

import re

import pytest

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.faults import faults_markdown
from houston.server.bench.faults.fuzz_bus import fuzz_bus
from houston.server.bench.faults.kill_collect import kill_collect
from houston.server.bench.faults.kill_eval import kill_eval
from houston.server.bench.faults.kill_labeller import kill_labeller
from houston.server.bench.faults.loopback import loopback_only
from houston.server.bench.faults.websocket_abuse import websocket_abuse

pytestmark = [pytest.mark.bus, pytest.mark.slow]


def _held(result: FaultResult) -> None:
    assert result.passed, result


def test_a_node_fuzzed_on_every_key_keeps_publishing_within_limits():
    result = fuzz_bus(per_key=24)
    _held(result)
    assert result.figures["node crashes"] == "0" and result.figures["joints outside limits"] == "0"


def test_eval_killed_at_random_moments_resumes_with_every_trial_once():
    _held(kill_eval(kills=2))


def test_collect_killed_mid_write_keeps_every_label_whole():
    result = kill_collect(kills=2)
    _held(result)
    assert result.figures["torn or unreadable"] == "0"


def test_the_console_killed_while_a_browser_labels_keeps_every_label_whole():
    result = kill_labeller(kills=2)
    _held(result)
    landed, while_labelling = (
        int(n) for n in re.findall(r"(\d+) (?:of \d+ landed|while labelling)", result.figures["kills"])
    )
    assert landed >= 1 and while_labelling >= 1, result
    assert int(result.figures["labels kept"].split()[0]) >= 1, result
    assert result.figures["torn or unreadable"] == "0" and result.figures["lines without a crop"] == "0"


def test_the_console_keeps_one_operator_and_serving_through_abuse():
    result = websocket_abuse(flood=60)
    _held(result)
    assert result.figures["tracebacks on stderr"] == "0", result


def test_the_console_and_its_node_listen_on_loopback_only():
    result = loopback_only()
    _held(result)
    assert result.figures["non-loopback"] == "0"


def test_the_table_marks_a_case_that_did_not_hold():
    lines = faults_markdown([FaultResult("a", True, {"x": "1"}), FaultResult("b", False)])
    assert lines[2] == "| a | yes | x: 1 |" and lines[3] == "| b | **no** |  |"


def test_a_short_soak_keeps_scoring_every_handover():
    from houston.server.bench.faults.soak import soak

    result = soak(handovers=2, realtime_factor=4.0)  # of the plumbing, not of pace
    assert result.figures["errors (not scored)"] == "0", result


def test_proc_net_addresses_read_as_written():
    from houston.server.bench.processes import proc_net_ip

    assert proc_net_ip("0100007F", 8) == "127.0.0.1"
    assert proc_net_ip("00000000", 8) == "0.0.0.0"
    assert proc_net_ip("00000000000000000000000001000000", 32) == "::1"
