"""`houston bench deadlines`: its report, the simulator case, and the node case run (how fast it
is, is the bench's to say)."""

import math
import signal

import pytest

from houston.server.bench.deadlines import DeadlineResult, seconds_until_disabled, simulated_per_wall_s
from houston.server.bench.target import Target


def test_the_report_gives_each_condition_its_targets_and_counts_the_misses():
    result = DeadlineResult(
        {
            "idle": [Target("faster than real time", "8.0", True)],
            "2 CPU hogs": [Target("faster than real time", "0.9", False), Target("stop", "1.1 s", True)],
        }
    )
    lines = result.lines()
    assert "load average before: 0.00 0.00 0.00" in lines[0]
    assert lines[1:] == [
        "idle:",
        "  target: faster than real time: 8.0, met",
        "2 CPU hogs:",
        "  target: faster than real time: 0.9, missed",
        "  target: stop: 1.1 s, met",
        "1 target(s) missed",
    ]
    assert DeadlineResult({"idle": [Target("x", "1", True)]}).lines()[-1] == "every target met"


def test_the_simulator_ratio_is_simulated_over_wall_time():
    assert simulated_per_wall_s(0.2) > 0


@pytest.mark.bus
@pytest.mark.slow
def test_a_hung_node_is_timed_and_its_client_closes():
    assert math.isfinite(seconds_until_disabled(signal.SIGSTOP, timeout_s=60.0))
