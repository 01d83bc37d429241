"""`houston bench console`: what an operator waits for. The console as `houston console` runs it
(the simulator node in its own process, the bus between them, the web server), optionally with
Chromium showing the page as a lab PC would, runs full handovers started as the Full handover
button starts them; idle, then with CPU-bound processes beside it.

Reported per condition: the handover's wall time (from the press to the outcome), the rate at
which arm state arrives over the bus, the longest gap between two state samples, the rate of
the console's view updates, and whether an arm was ever reported not ENABLED.
"""

from __future__ import annotations

import itertools
import statistics
import tempfile
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from houston.core.bench import load_bench_config
from houston.core.errors import HoustonError
from houston.core.interfaces import Arm, OperatingState
from houston.server.bench.cpu_load import cpu_hogs
from houston.server.bench.target import Target
from houston.server.bus.client import STALE_AFTER_S, BusConnection
from houston.server.bus.keys import MEASURED_JS
from houston.server.bus.local_rig import BusRig, free_local_port, local_sim_rig
from houston.server.console.app import ConsoleApp
from houston.server.console.chromium import chromium_path, open_console_page
from houston.server.console.headless import ConsoleConfig, HeadlessConsole


@dataclass(frozen=True)
class HandoverTiming:
    """One handover: configuration, outcome, wall time (s), state samples per second, longest
    state gap (s), view updates per second, states other than ENABLED seen."""

    config_id: int
    outcome: str
    wall_s: float
    state_hz: float
    longest_state_gap_s: float
    view_hz: float
    not_enabled: int


@dataclass(frozen=True)
class ConsoleBenchResult:
    """Handover timings per condition ("idle", "N CPU hogs")."""

    conditions: dict[str, list[HandoverTiming]]
    browser: bool

    def lines(self) -> list[str]:
        """The report: one row per condition, then each handover."""
        view = "shown in Chromium" if self.browser else "served (no browser attached)"
        out = [
            f"houston bench console: full handovers over the bus, the view {view}",
            "| condition | handovers done | wall s median (max) | state Hz min | longest state gap s"
            " | view Hz min | not ENABLED |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, runs in self.conditions.items():
            walls = [r.wall_s for r in runs]
            done = sum(r.outcome.endswith("done") for r in runs)
            out.append(
                f"| {name} | {done}/{len(runs)} | {statistics.median(walls):.1f} ({max(walls):.1f}) | "
                f"{min(r.state_hz for r in runs):.0f} | {max(r.longest_state_gap_s for r in runs):.3f} | "
                f"{min(r.view_hz for r in runs):.1f} | {sum(r.not_enabled for r in runs)} |"
            )
        every = [r for runs in self.conditions.values() for r in runs]
        gap = max(r.longest_state_gap_s for r in every)
        not_enabled = sum(r.not_enabled for r in every)
        out += [
            Target(
                f"longest state gap < {STALE_AFTER_S:.1f} s (the client's freshness rule), every condition",
                f"{gap:.3f} s",
                gap < STALE_AFTER_S,
            ).line(),
            Target("no arm read not ENABLED, any condition", str(not_enabled), not not_enabled).line(),
        ]
        for name, runs in self.conditions.items():
            for r in runs:
                out.append(
                    f"  {name}, configuration {r.config_id}: {r.outcome} in {r.wall_s:.1f} s, state "
                    f"{r.state_hz:.0f} Hz (gap <= {r.longest_state_gap_s:.3f} s), view {r.view_hz:.1f} Hz"
                )
        return out


class _StateWatch:
    """Arrival times of one arm's measured_js (a subscriber of its own) and how often any arm
    read other than ENABLED (polled every 10 ms)."""

    def __init__(self, connection: BusConnection, arms: Mapping[str, Arm]) -> None:
        self._arms = arms
        self.arrivals: list[float] = []
        self.not_enabled = 0
        self._stop = threading.Event()
        key = connection.bus.key(MEASURED_JS.for_arm(next(iter(arms))))
        self._sub = connection.session.declare_subscriber(
            key, lambda _: self.arrivals.append(time.monotonic())
        )
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()

    def _poll(self) -> None:
        while not self._stop.wait(0.01):
            self.not_enabled += sum(
                arm.operating_state() is not OperatingState.ENABLED for arm in self._arms.values()
            )

    def close(self) -> tuple[float, float]:
        """Stop; (samples per second, longest gap (s)) over the watch."""
        self._stop.set()
        self._thread.join(2.0)
        self._sub.undeclare()
        times = list(self.arrivals)
        if len(times) < 2:
            return 0.0, float("inf")
        gaps = [b - a for a, b in itertools.pairwise(times)]
        return (len(times) - 1) / (times[-1] - times[0]), max(gaps)


def _browser_page(url: str) -> tuple[Any, Any]:
    """Playwright and a Chromium browser with a page on the console (None, None if Playwright or
    Chromium is missing)."""
    if chromium_path() is None:
        return None, None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None, None
    playwright = sync_playwright().start()
    browser, _ = open_console_page(playwright, url)
    return playwright, browser


def bench_console(
    configs: tuple[int, ...], hogs: int = 2, browser: bool = True, demos: Path | None = None
) -> ConsoleBenchResult:
    """Full handovers in each configuration of `configs`, idle and beside `hogs` CPU hogs."""
    bench = load_bench_config()
    bus_rig = local_sim_rig(bench)
    scratch = tempfile.TemporaryDirectory()
    session = HeadlessConsole(bus_rig.rig, ConsoleConfig(demos=demos or Path(scratch.name) / "demos"))
    app = ConsoleApp(session, port=free_local_port())
    playwright = chromium = None
    try:
        if browser:
            playwright, chromium = _browser_page(app.url)
        conditions: dict[str, list[HandoverTiming]] = {}
        for name, load in (("idle", 0), (f"{hogs} CPU hogs", hogs)):
            with cpu_hogs(load):
                conditions[name] = [_one(session, app, bus_rig, config_id) for config_id in configs]
        return ConsoleBenchResult(conditions, chromium is not None)
    finally:
        if chromium is not None:
            chromium.close()
        if playwright is not None:
            playwright.stop()
        session.close()
        app.close()
        bus_rig.close()
        scratch.cleanup()


def _one(session: HeadlessConsole, app: ConsoleApp, bus_rig: BusRig, config_id: int) -> HandoverTiming:
    session.reset(config_id)
    if not session.worker.wait_idle(120):
        raise HoustonError(f"reset to configuration {config_id} did not finish")
    watch = _StateWatch(bus_rig.connection, bus_rig.rig.arms)
    refreshes, start = app.refreshes, time.monotonic()
    session.handover()
    finished = session.worker.wait_idle(600)
    wall = time.monotonic() - start
    views = app.refreshes - refreshes
    state_hz, longest_gap = watch.close()
    outcome = session.status().message if finished else "did not finish in 600 s"
    return HandoverTiming(config_id, outcome, wall, state_hz, longest_gap, views / wall, watch.not_enabled)
