"""The fault suite's kill -9 of `houston console` (its process group: the simulator node too) at
random moments while a browser (`ArrowPresser`) labels with the Label tab's arrows as fast as it
can. It must hold: every label the console showed is kept, no manifest line is torn or without
its crop, every crop reads, the dataset loads, and some kill cut a console off mid-labelling."""

from __future__ import annotations

import contextlib
import random
import re
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import child_with_arg, cli, kill_at_random

if TYPE_CHECKING:
    from houston.server.console.driver import ConsoleDriver

__all__ = [
    "LABEL_ARROWS",
    "LABEL_BUTTON",
    "LABEL_KILL_WINDOW_S",
    "LABEL_PRESS_S",
    "ArrowPresser",
    "kill_labeller",
    "labels_shown",
]

# The Label tab's arrow buttons, and the arrows pressed in turn (opposite steps keep the
# receiver near where it started).
LABEL_BUTTON = "Move the receiver and label"
LABEL_ARROWS = ("→", "←", "↑", "↓")
# Between two arrow presses (s): faster than the console writes a label, so a press often finds
# the last one still being written (and the console refuses it as busy).
LABEL_PRESS_S = 0.05
# Once the console writes labels, the kill comes within this many seconds (uniformly random).
LABEL_KILL_WINDOW_S = 3.0


def labels_shown(markdown: list[str]) -> int:
    """The labels the Label tab counts, all arms and axes together (-1 before it shows them)."""
    for text in markdown:
        if text.startswith("labels: "):
            return sum(int(n) for n in re.findall(r": (\d+)", text.split("\n", 1)[0]))
    return -1


def _accepting(port: int) -> bool:
    """Whether something accepts TCP connections on 127.0.0.1:`port` now."""
    import socket

    with socket.socket() as s:
        s.settimeout(0.5)
        return s.connect_ex(("127.0.0.1", port)) == 0


class ArrowPresser:
    """A browser labelling on the console at 127.0.0.1:`port` as fast as it can, on its own
    thread until `close()`: it takes control and presses LABEL_ARROWS in turn every
    LABEL_PRESS_S, and after the console dies connects to the next one. `labelling` is the
    process id (`console_pid()` when it connected) of the console it has seen write a label,
    None before; `cut_off` how many consoles died while it labelled on them; `shown` the most
    labels any console showed."""

    def __init__(self, port: int, console_pid: Callable[[], int | None]) -> None:
        self.port = port
        self._console_pid = console_pid
        self.labelling: int | None = None
        self.cut_off = 0
        self.shown = 0
        self._connected = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="houston-arrow-presser", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        import websockets

        from houston.server.console.driver import ConsoleClientError, ConsoleDriver

        while not self._stop.is_set():
            pid = self._console_pid()
            if pid is None or not _accepting(self.port):
                self._stop.wait(0.1)
                continue
            try:
                client = ConsoleDriver(f"http://127.0.0.1:{self.port}", timeout_s=5.0)
            except ConsoleClientError:
                self._stop.wait(0.1)
                continue
            self._connected.set()
            try:
                self._press(client, pid)
            except (ConsoleClientError, OSError, TimeoutError, websockets.WebSocketException):
                self.cut_off += self.labelling == pid  # the console died: on to the next one
            finally:
                with contextlib.suppress(OSError, TimeoutError, websockets.WebSocketException):
                    client.close()
                self._connected.clear()

    def _press(self, client: ConsoleDriver, pid: int) -> None:
        client.click("Take control")
        client.wait_for_text("control: browser", timeout_s=30)
        client.wait_for(lambda: labels_shown(client.markdown()) >= 0, "the label counts", 30)
        before = labels_shown(client.markdown())
        presses = 0
        while not self._stop.is_set():
            client.click(LABEL_BUTTON, LABEL_ARROWS[presses % len(LABEL_ARROWS)])
            presses += 1
            shown = labels_shown(client.markdown())
            self.shown = max(self.shown, shown)
            if shown > before:
                self.labelling = pid
            time.sleep(LABEL_PRESS_S)

    def close(self, notice_s: float = 5.0) -> None:
        """Stop pressing and leave, once the presser noticed (or `notice_s` passed) that the
        console it is connected to died."""
        deadline = time.monotonic() + notice_s
        while self._connected.is_set() and time.monotonic() < deadline:
            time.sleep(LABEL_PRESS_S)
        self._stop.set()
        self._thread.join(timeout=15.0)


def kill_labeller(kills: int, seed: int = 0) -> FaultResult:
    """kill -9 of `houston console` (its process group: the simulator node too) at a random
    moment while a browser labels with the arrows as fast as it can, `kills` times: every label
    the console showed is kept, no manifest line is torn or without its crop, every crop reads,
    the dataset loads."""
    import cv2

    from houston.control.demos import MANIFEST, DemoDataset
    from houston.core.records import read_jsonl
    from houston.server.bus.local_rig import free_local_port

    rng = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demos"
        port = free_local_port()  # every start serves here: the presser finds each one
        cmd = cli("console", "--port", str(port), "--demos", str(out), "--method", "open_loop")
        presser = ArrowPresser(port, lambda: child_with_arg(str(out)))

        def labelling() -> bool:
            pid = child_with_arg(str(out))
            return pid is not None and presser.labelling == pid

        t0 = time.monotonic()
        try:
            landed = kill_at_random(cmd, kills, rng, labelling, LABEL_KILL_WINDOW_S)
        finally:
            presser.close()
        wall = time.monotonic() - t0
        manifest = out / MANIFEST
        raw = (
            [line for line in manifest.read_bytes().splitlines() if line.strip()] if manifest.exists() else []
        )
        lines = read_jsonl(manifest)  # before the dataset opens and drops a torn last line
        entries = DemoDataset(out).entries()
        unreadable = sum(cv2.imread(str(out / e["crop"])) is None for e in entries)
        torn = len(raw) - len(lines)
        orphans = len(lines) - len(entries)
    held = (
        torn == unreadable == orphans == 0
        and len(entries) >= presser.shown
        and len(entries) > 0
        and presser.cut_off > 0
    )
    return FaultResult(
        "kill -9 of the console's labeller",
        held,
        {
            "kills": f"{landed} of {kills} landed, {presser.cut_off} while labelling",
            "labels kept": f"{len(entries)} (the console showed {presser.shown})",
            "torn or unreadable": str(torn + unreadable),
            "lines without a crop": str(orphans),
            "wall": f"{wall:.0f} s",
        },
    )
