"""`houston bench console`: what an operator waits for. The console as `houston console` runs it
(the simulator node in its own process, the bus between them, the web server), optionally with
Chromium showing the page as a lab PC would, runs full handovers started as the Full handover
button starts them; idle, then with CPU-bound processes beside it.

Reported per condition: the handover's wall time (from the press to the outcome), the rate at
which arm state arrives over the bus, the longest gap between two state samples, the rate of
the console's view updates, whether an arm was ever reported not ENABLED, how long the page took
to take a click (a mouse click on Take control / Release control in Chromium while the handover
runs, until the page shows the button's new label), and where the wall time went, phase by phase
(`console_timing`).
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
from houston.server.bench.console_timing import (
    CATEGORIES,
    PhaseTime,
    Timeline,
    breakdown,
    merged,
    onnx_timed,
    timed_rig,
)
from houston.server.bench.cpu_load import cpu_hogs
from houston.server.bench.target import Target
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import MEASURED_JS
from houston.server.bus.local_rig import BusRig, free_local_port, local_sim_rig
from houston.server.console.app import ConsoleApp
from houston.server.console.chromium import chromium_path, open_console_page
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.headless import HeadlessConsole

__all__ = [
    "CLICK_S",
    "CLICK_TIMEOUT_MS",
    "STATE_GAP_S",
    "ConsoleBenchResult",
    "HandoverTiming",
    "bench_console",
]

# Targets (issue 30): a handover from the button idle and beside the hogs (s), the longest state
# gap (s) and the slowest click the page takes (s).
WALL_IDLE_S, WALL_LOADED_S = 15.0, 18.0
STATE_GAP_S = 0.3
CLICK_S = 1.0
# How long a click may take before the bench gives up on it (ms).
CLICK_TIMEOUT_MS = 30_000


@dataclass(frozen=True)
class HandoverTiming:
    """One handover: configuration, outcome, wall time (s), state samples per second, longest
    state gap (s), view updates per second, states other than ENABLED seen, the page's click
    latencies (s) while it ran, and its wall time phase by phase."""

    config_id: int
    outcome: str
    wall_s: float
    state_hz: float
    longest_state_gap_s: float
    view_hz: float
    not_enabled: int
    click_s: tuple[float, ...] = ()
    phases: tuple[PhaseTime, ...] = ()


@dataclass(frozen=True)
class ConsoleBenchResult:
    """Handover timings per condition ("idle", "N CPU hogs")."""

    conditions: dict[str, list[HandoverTiming]]
    browser: bool

    def lines(self) -> list[str]:
        """The report: one row per condition, where the time went, the targets, each handover."""
        view = "shown in Chromium" if self.browser else "served (no browser attached)"
        out = [
            f"houston bench console: full handovers over the bus, the view {view}",
            "| condition | handovers done | wall s median (max) | state Hz min | longest state gap s"
            " | view Hz min | not ENABLED | click s max |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, runs in self.conditions.items():
            walls = [r.wall_s for r in runs]
            done = sum(r.outcome.endswith("done") for r in runs)
            clicks = [c for r in runs for c in r.click_s]
            out.append(
                f"| {name} | {done}/{len(runs)} | {statistics.median(walls):.1f} ({max(walls):.1f}) | "
                f"{min(r.state_hz for r in runs):.0f} | {max(r.longest_state_gap_s for r in runs):.3f} | "
                f"{min(r.view_hz for r in runs):.1f} | {sum(r.not_enabled for r in runs)} | "
                f"{f'{max(clicks):.2f}' if clicks else '-'} |"
            )
        out += self._where_the_time_goes()
        out += self._targets()
        for name, runs in self.conditions.items():
            for r in runs:
                out.append(
                    f"  {name}, configuration {r.config_id}: {r.outcome} in {r.wall_s:.1f} s, state "
                    f"{r.state_hz:.0f} Hz (gap <= {r.longest_state_gap_s:.3f} s), view {r.view_hz:.1f} Hz, "
                    f"{len(r.click_s)} clicks"
                )
        return out

    def _where_the_time_goes(self) -> list[str]:
        out = [
            "where a handover's wall time goes, per condition (mean s per handover; arm motion: "
            "simulated time at the node's pace and the commands' round trips; camera reads: windows "
            "rendered by the node and sent over the bus; other: planning, RANSAC, Python, a core)",
            f"| condition | phase | wall s | {' | '.join(CATEGORIES)} |",
            "|---|---|---|" + "---|" * len(CATEGORIES),
        ]
        for name, runs in self.conditions.items():
            phases = merged([p for r in runs for p in r.phases])
            n = max(1, len(runs))
            for p in [*phases, _total(phases)]:
                cells = " | ".join(f"{p.seconds[c] / n:.2f}" for c in CATEGORIES)
                out.append(f"| {name} | {p.phase} | {p.wall_s / n:.2f} | {cells} |")
        return out

    def _targets(self) -> list[str]:
        every = [r for runs in self.conditions.values() for r in runs]
        gap = max(r.longest_state_gap_s for r in every)
        not_enabled = sum(r.not_enabled for r in every)
        out = []
        for (name, runs), limit in zip(self.conditions.items(), (WALL_IDLE_S, WALL_LOADED_S), strict=False):
            # The handovers done: a failed one's length is the controller's (issue 31), not the console's.
            done = [r.wall_s for r in runs if r.outcome.endswith("done")]
            if not done:
                out.append(f"target: a handover from the button <= {limit:.0f} s ({name}): none done")
                continue
            worst = max(done)
            out.append(
                Target(
                    f"a handover from the button <= {limit:.0f} s ({name}, the handovers done)",
                    f"{worst:.1f} s",
                    worst <= limit,
                ).line()
            )
        out += [
            Target(
                f"longest state gap <= {STATE_GAP_S} s, every condition", f"{gap:.3f} s", gap <= STATE_GAP_S
            ).line(),
            Target("no arm read not ENABLED, any condition", str(not_enabled), not not_enabled).line(),
        ]
        clicks = [c for r in every for c in r.click_s]
        if clicks:
            worst = max(clicks)
            out.append(
                Target(
                    f"the page takes a click within {CLICK_S:.0f} s, every condition",
                    f"{worst:.2f} s",
                    worst <= CLICK_S,
                ).line()
            )
        else:
            out.append("target: the page takes a click: not measured (no browser)")
        return out


def _total(phases: list[PhaseTime]) -> PhaseTime:
    return PhaseTime(
        "all", sum(p.wall_s for p in phases), {c: sum(p.seconds[c] for p in phases) for c in CATEGORIES}
    )


class _StateWatch:
    """Arrival times of one arm's measured_js (a subscriber of its own), how often any arm read
    other than ENABLED, and the console's phase into `timeline` (both polled every 10 ms)."""

    def __init__(
        self, connection: BusConnection, arms: Mapping[str, Arm], session: HeadlessConsole, timeline: Timeline
    ) -> None:
        self._arms, self._session, self._timeline = arms, session, timeline
        self._stale: str | None = session.status().phase  # the last job's, until this one reports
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
            phase = self._session.status().phase
            if phase != self._stale:
                self._stale = None
                self._timeline.phase(phase, time.monotonic())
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


def _browser_page(url: str) -> tuple[Any, Any, Any]:
    """Playwright, a Chromium browser and its page on the console (None each if Playwright or
    Chromium is missing)."""
    if chromium_path() is None:
        return None, None, None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None, None, None
    playwright = sync_playwright().start()
    browser, page = open_console_page(playwright, url)
    return playwright, browser, page


# In the page: whether a button whose label starts with the argument is there.
_HAS_BUTTON_JS = "t => [...document.querySelectorAll('button')].some(b => b.textContent.startsWith(t))"
# How often (ms) the page looks for the new label.
_POLL_MS = 20


def _click_latency(page: Any, press: str, then: str) -> float:
    """Seconds from a mouse click on the button named `press` (where it is on the screen, as a
    person clicks: no wait for the page to settle first) to the page showing a button named
    `then`, looked for in the page itself every `_POLL_MS`."""
    box = page.get_by_role("button", name=press).first.bounding_box(timeout=CLICK_TIMEOUT_MS)
    start = time.monotonic()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.wait_for_function(_HAS_BUTTON_JS, arg=then, polling=_POLL_MS, timeout=CLICK_TIMEOUT_MS)
    return time.monotonic() - start


def bench_console(
    configs: tuple[int, ...], hogs: int = 2, browser: bool = True, demos: Path | None = None
) -> ConsoleBenchResult:
    """Full handovers in each configuration of `configs`, idle and beside `hogs` CPU hogs."""
    bench = load_bench_config()
    bus_rig = local_sim_rig(bench)
    timeline = Timeline()
    scratch = tempfile.TemporaryDirectory()
    session = HeadlessConsole(
        timed_rig(bus_rig.rig, timeline), ConsoleConfig(demos=demos or Path(scratch.name) / "demos")
    )
    app = ConsoleApp(session, port=free_local_port())
    playwright = chromium = page = None
    try:
        if browser:
            playwright, chromium, page = _browser_page(app.url)
        conditions: dict[str, list[HandoverTiming]] = {}
        with onnx_timed(timeline):
            for name, load in (("idle", 0), (f"{hogs} CPU hogs", hogs)):
                with cpu_hogs(load):
                    conditions[name] = [
                        _one(session, app, bus_rig, timeline, page, config_id) for config_id in configs
                    ]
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


def _one(
    session: HeadlessConsole, app: ConsoleApp, bus_rig: BusRig, timeline: Timeline, page: Any, config_id: int
) -> HandoverTiming:
    session.reset(config_id)
    if not session.worker.wait_idle(120):
        raise HoustonError(f"reset to configuration {config_id} did not finish")
    watch = _StateWatch(bus_rig.connection, bus_rig.rig.arms, session, timeline)
    refreshes, start = app.refreshes, time.monotonic()
    timeline.phase("start", start)
    session.handover()
    ended: list[float] = []

    def wait_for_the_end() -> None:
        if session.worker.wait_idle(600):
            ended.append(time.monotonic())

    waiter = threading.Thread(target=wait_for_the_end, daemon=True)
    waiter.start()
    clicks: list[float] = []
    while waiter.is_alive() and page is not None:
        # While the handover runs, as a supervisor would: take control, then give it back.
        clicks.append(_click_latency(page, "Take control", "Release control (browser"))
        clicks.append(_click_latency(page, "Release control (browser", "Take control"))
    waiter.join(600)
    finished = bool(ended)
    end = ended[0] if ended else time.monotonic()
    wall = end - start
    views = app.refreshes - refreshes
    state_hz, longest_gap = watch.close()
    outcome = session.status().message if finished else "did not finish in 600 s"
    phases = tuple(breakdown(timeline, start, end))
    return HandoverTiming(
        config_id,
        outcome,
        wall,
        state_hz,
        longest_gap,
        views / wall,
        watch.not_enabled,
        tuple(clicks),
        phases,
    )
