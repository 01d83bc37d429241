"""Bringing up `houston console`: the simulator as a bus node (or a robot already on the bus),
the bus arms, cameras and simulator services, the session and the web server."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from houston.core.bench import ARM_NAMES, BenchConfig
from houston.core.errors import BusUnavailable, HoustonError
from houston.core.rig import Rig
from houston.server.bus.client import BusCamera, BusConnection, BusDepthCamera, BusSimControl, bus_arm
from houston.server.bus.session import client_bus, open_session

CAMERAS = ("stereo_left", "stereo_right", "overhead")


def free_local_port() -> int:
    """A TCP port on 127.0.0.1 nobody listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serving_port(host: str, port: int) -> int:
    """The port the console will serve on: `port` itself if it can be bound on `host` now, a free
    one if `port` is 0; a HoustonError naming the port otherwise (never another port instead)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as servers bind: a listener blocks it
        try:
            s.bind((host, port))
        except OSError as exc:
            raise HoustonError(
                f"cannot serve on {host} port {port}: {exc.strerror or exc}; choose another with --port"
                " (--port 0: any free port)"
            ) from None
        return int(s.getsockname()[1])


def start_sim_node(endpoint: str, bench: Path | None = None) -> subprocess.Popen:
    """`houston sim --listen ENDPOINT` in a child process."""
    cmd = [sys.executable, "-m", "houston.server.cli", "sim", "--listen", endpoint]
    if bench is not None:
        cmd += ["--bench", str(bench)]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


@dataclass
class BusRig:
    """The arms, cameras and (for the simulator) its services, over one bus connection."""

    rig: Rig
    cameras: dict[str, BusCamera]
    depth: BusDepthCamera
    connection: BusConnection
    node: subprocess.Popen | None = None

    def close(self) -> None:
        for camera in self.cameras.values():
            camera.close()
        self.depth.close()
        self.connection.session.close()
        if self.node is not None and self.node.poll() is None:
            self.node.terminate()
            self.node.wait(10)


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
                err = node.stderr.read().decode()[-500:] if node.stderr is not None else ""
                raise BusUnavailable(f"the simulator node exited: {err}")
            if time.monotonic() > deadline:
                raise BusUnavailable(f"{arm.name} did not appear on {endpoint} within {timeout_s:.0f} s")
    sim = BusSimControl(connection, list(arms.values())) if simulator else None
    cameras = {name: BusCamera(connection, name, bench, rendered=simulator) for name in CAMERAS}
    depth = BusDepthCamera(connection, cameras["stereo_left"])
    rig = Rig(arms, cameras, bench, depth=depth, sim=sim)
    return BusRig(rig, cameras, depth, connection, node)
