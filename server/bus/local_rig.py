"""Bringing up a bus rig on this machine: a simulator node as a child process (`houston sim`),
the bus arms, cameras and simulator services connected to it, and the free loopback port they
meet on. `houston console`, the benches and the tests start their simulators this way."""

from __future__ import annotations

import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from houston.core.bench import ARM_NAMES, BenchConfig
from houston.core.errors import BusUnavailable
from houston.core.rig import Rig
from houston.server.bus.arm import bus_arm
from houston.server.bus.camera import BusCamera, BusDepthCamera
from houston.server.bus.connection import BusConnection
from houston.server.bus.sim_control import BusSimControl
from houston.server.bus.zenoh_session import client_bus, open_session
from houston.sim.look import Look

__all__ = [
    "CAMERAS",
    "BusRig",
    "connect_bus_rig",
    "free_local_port",
    "local_sim_rig",
    "node_error",
    "node_exit",
    "reap_node",
    "start_sim_node",
    "stop_node",
]

CAMERAS = ("stereo_left", "stereo_right", "overhead")


def free_local_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_sim_node(
    endpoint: str, bench: Path | None = None, realtime_factor: float = 1.0, look: Look | None = None
) -> subprocess.Popen:
    """`houston sim --listen ENDPOINT` in a child process, `realtime_factor` simulated seconds per
    wall second (> 1 only for tests and benches of the plumbing: a robot runs at 1), its cameras
    drawn in `look` (none: pybullet's), stopping by itself if this process is killed outright; its stderr
    goes to an unnamed temporary file (a pipe nobody reads would block the node once full), read
    by `node_error`."""
    cmd = [sys.executable, "-m", "houston.server.cli", "sim", "--listen", endpoint, "--exit-with-parent"]
    if bench is not None:
        cmd += ["--bench", str(bench)]
    if realtime_factor != 1.0:
        cmd += ["--realtime-factor", f"{realtime_factor:g}"]
    if look is not None:
        cmd += look.argv()
    log = tempfile.TemporaryFile()
    node = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=log)
    node.stderr = log  # a file, where Popen would put a pipe
    return node


def node_exit(node: subprocess.Popen) -> str:
    """How a finished node ended: its exit status or the signal that killed it."""
    code = node.returncode
    if code is not None and code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit status {code}"


def node_error(node: subprocess.Popen) -> str:
    """The last lines the node wrote to stderr."""
    log = node.stderr
    if log is None:
        return ""
    log.seek(0)
    return log.read().decode(errors="replace")[-500:].strip()


@dataclass
class BusRig:
    """The arms, cameras and (for the simulator) its services, over one bus connection."""

    rig: Rig
    cameras: dict[str, BusCamera]
    depth: BusDepthCamera
    connection: BusConnection
    node: subprocess.Popen | None = None

    def close(self, timeout_s: float = 10.0) -> None:
        """Leave the bus; a simulator node we started is asked to stop (SIGTERM) at once and
        killed if it has not exited within `timeout_s`."""
        stop_node(self.node)
        for camera in self.cameras.values():
            camera.close()
        self.depth.close()
        self.connection.session.close()
        reap_node(self.node, timeout_s)


def stop_node(node: subprocess.Popen | None) -> None:
    """Ask a simulator node we started to stop (it exits within about a second)."""
    if node is not None and node.poll() is None:
        node.terminate()


def reap_node(node: subprocess.Popen | None, timeout_s: float) -> None:
    """Wait for a node asked to stop; kill it after `timeout_s`."""
    if node is None:
        return
    try:
        node.wait(timeout_s)
    except subprocess.TimeoutExpired:
        node.kill()
        node.wait(5)


def connect_bus_rig(
    endpoint: str,
    bench: BenchConfig,
    simulator: bool,
    node: subprocess.Popen | None = None,
    timeout_s: float = 60.0,
) -> BusRig:
    """Connect to a simulator node or a robot at `endpoint` and wait until both arms report."""
    bus = client_bus(endpoint)
    connection = BusConnection(open_session(bus), bus, expect_sim_token=simulator)
    arms = {name: bus_arm(connection, name, bench) for name in ARM_NAMES}
    deadline = time.monotonic() + timeout_s
    for arm in arms.values():
        while not arm.wait_connected(1.0):
            if node is not None and node.poll() is not None:
                raise BusUnavailable(f"the simulator node exited: {node_error(node)}")
            if time.monotonic() > deadline:
                raise BusUnavailable(f"{arm.name} did not appear on {endpoint} within {timeout_s:.0f} s")
    sim = BusSimControl(connection, list(arms.values())) if simulator else None
    cameras = {name: BusCamera(connection, name, bench, rendered=simulator) for name in CAMERAS}
    depth = BusDepthCamera(connection, cameras["stereo_left"])
    rig = Rig(arms, cameras, bench, depth=depth, sim=sim)
    return BusRig(rig, cameras, depth, connection, node)


def local_sim_rig(bench: BenchConfig, realtime_factor: float = 1.0, look: Look | None = None) -> BusRig:
    """A simulator node started on a free loopback port and the bus rig connected to it, as
    `houston console` runs them (for benches and tests; `realtime_factor` and `look` as
    `start_sim_node`)."""
    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = start_sim_node(endpoint, realtime_factor=realtime_factor, look=look)
    return connect_bus_rig(endpoint, bench, simulator=True, node=node)
