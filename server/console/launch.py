"""Bringing up `houston console`: the simulator as a bus node (or a robot already on the bus),
the bus arms, cameras and simulator services, the session and the web server."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from houston.core.bench import ARM_NAMES, BenchConfig
from houston.core.errors import BusUnavailable, HoustonError, Interrupted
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


def start_sim_node(
    endpoint: str, bench: Path | None = None, realtime_factor: float = 1.0
) -> subprocess.Popen:
    """`houston sim --listen ENDPOINT` in a child process, `realtime_factor` simulated seconds per
    wall second (> 1 only for tests and benches of the plumbing: a robot runs at 1); its stderr
    goes to an unnamed temporary file (a pipe nobody reads would block the node once full), read
    by `node_error`."""
    cmd = [sys.executable, "-m", "houston.server.cli", "sim", "--listen", endpoint]
    if bench is not None:
        cmd += ["--bench", str(bench)]
    if realtime_factor != 1.0:
        cmd += ["--realtime-factor", f"{realtime_factor:g}"]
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


# How often (s) the console looks whether the simulator node it started still runs.
NODE_WATCH_S = 0.5

# The most a stop may take (s) from Ctrl-C or SIGTERM until the console and its simulator node
# are gone: what has not closed by then is cut off.
STOP_WITHIN_S = 2.0


@contextmanager
def stop_on_signals(node: Callable[[], subprocess.Popen | None]) -> Iterator[None]:
    """Within it, the first SIGINT or SIGTERM raises Interrupted in the main thread (later ones
    are ignored, so closing is not cut short) and arms a watchdog that kills the simulator node
    `node()` and ends the process with status 130 if it still runs STOP_WITHIN_S after the signal
    (a thread left behind by an interrupted startup must not keep it alive)."""
    fired = threading.Event()

    def watchdog() -> None:
        time.sleep(STOP_WITHIN_S - 0.3)
        child = node()
        if child is not None and child.poll() is None:
            child.kill()
        print("houston: interrupted (closing took too long)", file=sys.stderr, flush=True)
        os._exit(130)

    def handler(signum: int, _frame: object) -> None:
        if fired.is_set():
            return
        fired.set()
        threading.Thread(target=watchdog, name="houston-stop-watchdog", daemon=True).start()
        raise Interrupted(f"stopped by {signal.Signals(signum).name}")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            if not fired.is_set():
                signal.signal(sig, old)


@dataclass(frozen=True)
class ConsoleLaunch:
    """What `houston console` was asked for (checked by the CLI before anything starts)."""

    robot: bool
    endpoint: str
    host: str
    port: int
    method: str
    demos: Path
    bench: Path | None


def run_console(launch: ConsoleLaunch) -> None:
    """Start the simulator node (unless `robot`), connect, serve the console until Ctrl-C or
    SIGTERM; then stop everything, the node included, within STOP_WITHIN_S."""
    from houston.core.bench import load_bench_config
    from houston.server.console.app import ConsoleApp
    from houston.server.console.session import ConsoleConfig, ConsoleSession

    bench = load_bench_config(launch.bench)
    config = ConsoleConfig(launch.method, launch.demos)
    node: subprocess.Popen | None = None
    bus_rig: BusRig | None = None
    session: ConsoleSession | None = None
    app: ConsoleApp | None = None
    with stop_on_signals(lambda: node):
        try:
            if not launch.robot:
                node = start_sim_node(launch.endpoint, launch.bench)
            where = "the robot" if launch.robot else "the simulator"
            print(f"connecting to {where} on {launch.endpoint} ...", flush=True)
            bus_rig = connect_bus_rig(launch.endpoint, bench, simulator=not launch.robot, node=node)
            session = ConsoleSession(bus_rig.rig, config)
            app = ConsoleApp(session, launch.host, launch.port)
            print(f"HOUSTON console on {app.url} (Ctrl-C to stop)", flush=True)
            print(f"demonstrations go to {config.demos}", flush=True)
            while True:
                time.sleep(NODE_WATCH_S)
                if node is not None and node.poll() is not None:
                    # The arms already read DISABLED (their state stopped); a new node on the same
                    # endpoint brings them back, and the operator resets to carry on.
                    print(f"the simulator node exited ({node_exit(node)}); starting it again", flush=True)
                    node = start_sim_node(launch.endpoint, launch.bench)
                    bus_rig.node = node
        finally:
            stop_node(node)
            if session is not None:
                session.close(timeout_s=0.5)
            if app is not None:
                app.close()
            if bus_rig is not None:
                bus_rig.close(timeout_s=1.0)
            else:
                reap_node(node, 1.0)


def local_sim_rig(bench: BenchConfig, realtime_factor: float = 1.0) -> BusRig:
    """A simulator node started on a free loopback port and the bus rig connected to it, as
    `houston console` runs them (for benches and tests; `realtime_factor` as `start_sim_node`)."""
    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = start_sim_node(endpoint, realtime_factor=realtime_factor)
    return connect_bus_rig(endpoint, bench, simulator=True, node=node)
