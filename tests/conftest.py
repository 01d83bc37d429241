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


def grasp_with_receiver(world, lateral_offset_m=0.0, receiver="PSM2", arc_rad=None):
    """Send `receiver` to the true needle (ground truth, for the test) from above at arc angle
    `arc_rad` (none: 35 deg), `lateral_offset_m` to the side, and close its jaws; the arm."""
    import numpy as np

    from houston.core.tool import LND_JAW
    from houston.core.transforms import make_T
    from houston.server.datasets.open_loop_handover import receiver_grasp_pose
    from houston.sim.arm import SimArm

    arm = SimArm(world, receiver)
    angle = np.deg2rad(35) if arc_rad is None else arc_rad
    T = receiver_grasp_pose(world.T_world_needle(), world.needle, angle)
    T = T @ make_T(p=np.array([0.0, lateral_offset_m, 0.0]))
    arm.jaw_move(LND_JAW.open_rad)
    assert arm.move_cp(T @ make_T(p=np.array([0, 0, -0.01]))).accepted
    arm.wait()
    assert arm.move_cp(T).accepted
    arm.wait()
    arm.jaw_move(LND_JAW.closed_rad)
    arm.wait()
    return arm
