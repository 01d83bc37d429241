"""The console's port: a taken port is an error naming it (no silent fallback to another);
port 0 picks a free one."""

import socket
import subprocess
import sys

import pytest

from houston.core.errors import HoustonError
from houston.server.console.launch import serving_port


@pytest.fixture
def listener():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    yield s.getsockname()[1]
    s.close()


def test_a_taken_port_is_refused_by_name(listener):
    with pytest.raises(HoustonError, match=f"port {listener}"):
        serving_port("127.0.0.1", listener)


def test_port_zero_picks_a_free_port():
    port = serving_port("127.0.0.1", 0)
    assert 0 < port < 65536
    assert serving_port("127.0.0.1", port) == port


@pytest.mark.slow
def test_the_console_on_a_taken_port_exits_with_one_line_and_starts_nothing(listener):
    run = subprocess.run(
        [sys.executable, "-m", "houston.server.cli", "console", "--port", str(listener)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    assert f"port {listener}" in run.stderr and "Traceback" not in run.stderr
    assert "connecting" not in run.stdout  # failed before starting the simulator node
