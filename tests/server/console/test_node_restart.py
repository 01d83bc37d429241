"""kill -9 of the simulator node during a console handover: the arms read DISABLED within a
second, Stop still works, the console starts the node again, and Reset carries on."""

import pytest

from houston.server.bench.faults.kill_node import kill_node_under_console

pytestmark = [pytest.mark.bus, pytest.mark.slow]


def test_a_node_killed_during_a_handover_is_shown_lost_and_started_again():
    result = kill_node_under_console(during_handover_s=2.0)
    assert result.passed, result
    assert (
        float(result.figures["arms shown lost after"].split()[0]) < 1.5
    )  # one view refresh past the 1 s rule
