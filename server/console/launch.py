"""Bringing up `houston console`: the simulator as a bus node (or a robot already on the bus),
connected through `bus.local_rig`, the headless console and the web server; stopping all of it
on a signal within STOP_WITHIN_S."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from houston.core.errors import HoustonError, Interrupted
from houston.core.interrupts import note_interrupt, raise_if_interrupted
from houston.server.bus.local_rig import (
    BusRig,
    connect_bus_rig,
    node_exit,
    reap_node,
    start_sim_node,
    stop_node,
)
from houston.sim.look import Look

if TYPE_CHECKING:
    from houston.server.console.access import Access
    from houston.server.datasets.mask_labels import MaskLabelSession

__all__ = [
    "NODE_WATCH_S",
    "STOP_WITHIN_S",
    "ConsoleLaunch",
    "mask_session",
    "run_console",
    "serving_port",
    "stop_on_signals",
]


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
        note_interrupt(signum)
        if fired.is_set():
            return
        fired.set()
        threading.Thread(target=watchdog, name="houston-stop-watchdog", daemon=True).start()
        raise Interrupted(f"stopped by {signal.Signals(signum).name}")

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        raise_if_interrupted()  # one came while modules loaded, and was swallowed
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
    look: Look = field(default_factory=Look)
    pairs: Path | None = None  # snapshots for the Masks tab, labelled into `labels`
    labels: Path | None = None
    access: Access | None = None  # sign-in (required off loopback: `access.needs_gate`)


def mask_session(launch: ConsoleLaunch) -> MaskLabelSession | None:
    """The Masks tab's labelling session, where the console was given snapshots to label."""
    if launch.pairs is None or launch.labels is None:
        return None
    from houston.server.datasets.mask_labels import DEFAULT_WIRE_DIAMETER_M, MaskLabelSession
    from houston.server.datasets.pair_estimates import make_estimator

    return MaskLabelSession(launch.pairs, launch.labels, make_estimator(), DEFAULT_WIRE_DIAMETER_M)


def run_console(launch: ConsoleLaunch) -> None:
    """Start the simulator node (unless `robot`), connect, serve the console until Ctrl-C or
    SIGTERM; then stop everything, the node included, within STOP_WITHIN_S."""
    from houston.core.bench import load_bench_config
    from houston.server.console.app import ConsoleApp
    from houston.server.console.console_config import ConsoleConfig
    from houston.server.console.headless import HeadlessConsole

    bench = load_bench_config(launch.bench)
    config = ConsoleConfig(launch.method, launch.demos, bench=launch.bench)
    node: subprocess.Popen | None = None
    bus_rig: BusRig | None = None
    session: HeadlessConsole | None = None
    app: ConsoleApp | None = None
    with stop_on_signals(lambda: node):
        try:
            if not launch.robot:
                node = start_sim_node(launch.endpoint, launch.bench, look=launch.look)
            where = "the robot" if launch.robot else "the simulator"
            print(f"connecting to {where} on {launch.endpoint} ...", flush=True)
            bus_rig = connect_bus_rig(launch.endpoint, bench, simulator=not launch.robot, node=node)
            session = HeadlessConsole(bus_rig.rig, config)
            app = ConsoleApp(
                session, launch.host, launch.port, masks=mask_session(launch), access=launch.access
            )
            print(f"HOUSTON console on {app.url} (Ctrl-C to stop)", flush=True)
            for line in app.gate.sign_in_lines() if app.gate is not None else ():
                print(line, flush=True)
            print(f"demonstrations go to {config.demos}", flush=True)
            while True:
                time.sleep(NODE_WATCH_S)
                raise_if_interrupted()  # one was swallowed where it was raised
                if node is not None and node.poll() is not None:
                    # The arms already read DISABLED (their state stopped); a new node on the same
                    # endpoint brings them back, and the operator resets to carry on.
                    print(f"the simulator node exited ({node_exit(node)}); starting it again", flush=True)
                    node = start_sim_node(launch.endpoint, launch.bench, look=launch.look)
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
