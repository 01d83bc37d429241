"""`houston bench deadlines`: the wall-clock promises, each timed idle and beside CPU-bound
processes against its target. The tests check that each thing happens; this says how fast.

- the simulator runs faster than real time (simulated seconds per wall second, no rendering);
- a simulator node killed (SIGKILL) or hung (SIGSTOP) reads DISABLED at its client within the
  client's freshness rule plus `NOTICE_MARGIN_S`;
- `houston console` stops, its simulator node and the node's render workers with it, within
  `STOP_WITHIN_S` of SIGTERM or Ctrl-C at each moment: loading, connecting, serving.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from houston.core.bench import load_bench_config
from houston.core.interfaces import OperatingState
from houston.server.bench.cpu_load import cpu_hogs
from houston.server.bench.processes import alive, descendants, read_until
from houston.server.bench.target import Target
from houston.server.bus.arm import bus_arm
from houston.server.bus.connection import STALE_AFTER_S, BusConnection
from houston.server.bus.local_rig import free_local_port, start_sim_node
from houston.server.bus.zenoh_session import client_bus, open_session
from houston.server.console.launch import STOP_WITHIN_S
from houston.sim.world import SimWorld

__all__ = [
    "CASES",
    "CASE_TIMEOUT_S",
    "NOTICE_MARGIN_S",
    "REALTIME_SPAN_S",
    "STOP_MOMENTS",
    "DeadlineResult",
    "bench_deadlines",
    "notice_targets",
    "realtime_target",
    "seconds_until_disabled",
    "simulated_per_wall_s",
    "start_console",
    "start_houston",
    "stop",
    "stop_targets",
    "wait_for_moment",
]

# How long after the freshness rule (s) a dead or hung node may take to read DISABLED: the
# client's own polling and the machine's scheduling.
NOTICE_MARGIN_S = 0.5

# Simulated seconds the real-time case runs.
REALTIME_SPAN_S = 2.0

# How long (s) any one step of a case may wait before the case is a failure (a node coming up,
# a console printing a line).
CASE_TIMEOUT_S = 120.0

# When a console is signalled: (moment, signal, sent to the process group as a terminal's Ctrl-C).
STOP_MOMENTS: tuple[tuple[str, signal.Signals, bool], ...] = (
    ("loading", signal.SIGTERM, False),
    ("connecting", signal.SIGINT, True),
    ("serving", signal.SIGTERM, False),
    ("serving", signal.SIGINT, True),
)


@dataclass(frozen=True)
class DeadlineResult:
    """Each condition ("idle", "N CPU hogs") and the targets measured in it."""

    conditions: dict[str, list[Target]]
    load_average: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def lines(self) -> list[str]:
        """The report: per condition, one line per target."""
        load = " ".join(f"{x:.2f}" for x in self.load_average)
        out = [f"houston bench deadlines: each promise, idle and under load (load average before: {load})"]
        for name, targets in self.conditions.items():
            out.append(f"{name}:")
            out += [f"  {t.line()}" for t in targets]
        missed = sum(not t.met for targets in self.conditions.values() for t in targets)
        out.append(f"{missed} target(s) missed" if missed else "every target met")
        return out


# ------------------------------------------------------------------------------------ simulator
def simulated_per_wall_s(span_s: float = REALTIME_SPAN_S) -> float:
    """Simulated seconds per wall second over `span_s` of the bench at rest (no rendering)."""
    world = SimWorld(load_bench_config())
    try:
        world.reset(0)
        t0, wall = world.time_s, time.perf_counter()
        world.run_until(lambda: False, span_s)
        return (world.time_s - t0) / (time.perf_counter() - wall)
    finally:
        world.close()


def realtime_target() -> Target:
    ratio = simulated_per_wall_s()
    return Target("faster than real time (simulated s per wall s > 1)", f"{ratio:.1f}", ratio > 1)


# ------------------------------------------------------------------------------ a node that fails
def seconds_until_disabled(sig: signal.Signals, timeout_s: float = 10.0) -> float:
    """Start a simulator node, connect a client, send the node `sig`; the seconds until the
    client reads an arm DISABLED (inf if it never does within `timeout_s`)."""
    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = start_sim_node(endpoint)
    bus = client_bus(endpoint)
    session = open_session(bus)
    try:
        connection = BusConnection(session, bus)
        arm = bus_arm(connection, "PSM1", load_bench_config())
        if not arm.wait_connected(CASE_TIMEOUT_S):
            return float("inf")
        sent = time.monotonic()
        os.kill(node.pid, sig)
        while time.monotonic() - sent < timeout_s:
            if arm.operating_state() is OperatingState.DISABLED:
                return time.monotonic() - sent
            time.sleep(0.01)
        return float("inf")
    finally:
        # The node goes first: closing a session whose peer is stopped waits for it and times out.
        with contextlib.suppress(ProcessLookupError):
            os.kill(node.pid, signal.SIGCONT)
        node.kill()
        node.wait(10)
        session.close()


def notice_targets() -> list[Target]:
    limit = STALE_AFTER_S + NOTICE_MARGIN_S
    out = []
    for what, sig in (("killed", signal.SIGKILL), ("hung", signal.SIGSTOP)):
        took = seconds_until_disabled(sig)
        what_s = f"a {what} node read DISABLED within {limit:.1f} s"
        out.append(Target(what_s, f"{took:.2f} s", took <= limit))
    return out


# ------------------------------------------------------------------------- a console that stops
def start_console(cwd: Path) -> subprocess.Popen:
    """`houston console --port 0` started as `start_houston` starts a command."""
    return start_houston(cwd, "console", "--port", "0")


def start_houston(cwd: Path, *args: str) -> subprocess.Popen:
    """`houston ARGS...` started from `cwd`, its per-user data under `cwd/data`, in a session of
    its own (so a signal to its group reaches what it starts, as a terminal's does); stdout and
    stderr merged, as text."""
    env = dict(os.environ, XDG_DATA_HOME=str(cwd / "data"))
    return subprocess.Popen(
        [sys.executable, "-m", "houston.server.cli", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def wait_for_moment(proc: subprocess.Popen, moment: str) -> str:
    """Let a console started by `start_console` reach `moment` (loading, connecting, serving);
    its output so far."""
    if moment == "loading":
        time.sleep(1.0)
        return ""
    if moment == "connecting":
        out = read_until(proc, "connecting to the simulator", CASE_TIMEOUT_S)
        time.sleep(0.5)
        return out
    return read_until(proc, "HOUSTON console on", CASE_TIMEOUT_S)


def stop(proc: subprocess.Popen, sig: signal.Signals, group: bool) -> tuple[float, list[int]]:
    """Send `sig` (to the whole process group if `group`); the seconds until the console and
    every process below it are gone (waiting at most 10 s), and those still alive then."""
    family = sorted(descendants(proc.pid) - {proc.pid})
    sent = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    while any(alive(p) for p in family) and time.monotonic() - sent < 10:
        time.sleep(0.02)
    return time.monotonic() - sent, [p for p in family if alive(p)]


def stop_targets() -> list[Target]:
    out = []
    for moment, sig, group in STOP_MOMENTS:
        what = f"{sig.name} while {moment}: the console and its node gone within {STOP_WITHIN_S:.1f} s"
        with tempfile.TemporaryDirectory() as tmp:
            proc = start_console(Path(tmp))
            said = wait_for_moment(proc, moment)
            if proc.poll() is not None:
                last = said.strip().splitlines()[-1:] or [f"exit status {proc.returncode}"]
                out.append(Target(what, f"the console ended before the signal: {last[0]}", False))
                continue
            took, left = stop(proc, sig, group)
        measured = f"{took:.2f} s" + (f", {len(left)} process(es) left" if left else "")
        out.append(Target(what, measured, took < STOP_WITHIN_S and not left))
    return out


CASES: tuple[Callable[[], Target | list[Target]], ...] = (realtime_target, notice_targets, stop_targets)


def bench_deadlines(hogs: int = 2) -> DeadlineResult:
    """Every case idle, then beside `hogs` CPU-bound processes (if `hogs` > 0)."""
    load_average = os.getloadavg()
    conditions: dict[str, list[Target]] = {}
    for name, load in [("idle", 0)] + ([(f"{hogs} CPU hogs", hogs)] if hogs else []):
        with cpu_hogs(load):
            targets: list[Target] = []
            for case in CASES:
                found = case()
                targets += found if isinstance(found, list) else [found]
            conditions[name] = targets
    return DeadlineResult(conditions, load_average)
