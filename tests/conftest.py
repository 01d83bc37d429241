"""Test-suite settings: property tests are derandomised so every run checks the same cases."""

from hypothesis import settings

settings.register_profile("houston", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("houston")


import os  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import pytest  # noqa: E402

from houston.server.bus.local_rig import free_local_port  # noqa: E402


def free_port() -> int:
    return free_local_port()


class NodeProcess:
    """A `houston sim` node in a subprocess on its own loopback port."""

    def __init__(self, endpoint: str, extra: tuple[str, ...]) -> None:
        self.endpoint = endpoint
        self.extra = extra
        self.proc: subprocess.Popen | None = None

    def start(self) -> None:
        cmd = [sys.executable, "-m", "houston.server.cli", "sim", "--listen", self.endpoint, *self.extra]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def signal(self, sig: int) -> None:
        assert self.proc is not None
        os.kill(self.proc.pid, sig)

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGCONT)
            self.proc.kill()
            self.proc.wait(10)


@pytest.fixture
def sim_node():
    """Factory: start a simulator node subprocess; all are killed at the end of the test."""
    nodes: list[NodeProcess] = []

    def start(*extra: str) -> NodeProcess:
        node = NodeProcess(f"tcp/127.0.0.1:{free_port()}", extra)
        node.start()
        nodes.append(node)
        return node

    yield start
    for node in nodes:
        node.kill()


@pytest.fixture(scope="session")
def gentle_sim_options():
    """Half the arm's cable error, for tests of the handover loop's plumbing rather than of the
    error model: the grasps of their scenes hold, so every phase runs."""
    from houston.sim.cable_error import CableErrorConfig
    from houston.sim.world import SimOptions

    return SimOptions(cable=CableErrorConfig().scaled(0.5))
