"""`houston bench faults`: how the system holds up under faults and bad input, as a table.

Cases (each returns one row: passed or not, and its figures):
- bus fuzz: malformed samples on every command and query key of a simulator node;
- kill -9 of `houston eval` at random moments, then resume: no trial lost or counted twice;
- kill -9 of `houston collect` mid-write: no label lost or torn, the dataset loads;
- kill -9 of `houston console` while a browser labels with the arrows: no label it showed is
  lost, none torn, the dataset loads;
- kill -9 of the simulator node during a console handover: arms shown lost, Stop, the node
  started again, Reset;
- the console's websocket: two browsers contending, undecodable messages and a flood, a
  browser that leaves; share links refused; no traceback on stderr;
- security: every process `houston console` starts listens on loopback only (from /proc/net);
- bad input to every command (`bad_input`): exit status 2, one line naming the problem, no
  traceback;
- soak: consecutive handovers in one console session over the bus, memory growth.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import logging
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from houston.core.bench import load_bench_config
from houston.core.dh import PSM_LND_DH
from houston.server.bench.bad_input import bad_input_case
from houston.server.bench.fault_case import FaultConfig, FaultResult

if TYPE_CHECKING:
    from houston.server.console.driver import ConsoleDriver


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "houston.server.cli", *args]


# ---------------------------------------------------------------------------------------- bus fuzz
def _fuzz_payloads(rng: random.Random, valid: list[bytes], n: int) -> list[bytes]:
    """Malformed payloads: truncated or bit-flipped valid CDR, random bytes, empty, huge, the
    valid messages of other keys (wrong types)."""
    out: list[bytes] = []
    for i in range(n):
        base = valid[i % len(valid)]
        kind = i % 6
        if kind == 0:
            out.append(base[: rng.randrange(0, max(1, len(base)))])
        elif kind == 1:
            flipped = bytearray(base)
            for _ in range(4):
                flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
            out.append(bytes(flipped))
        elif kind == 2:
            out.append(bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 300))))
        elif kind == 3:
            out.append(b"")
        elif kind == 4:
            out.append(b"\x00\x01\x00\x00" + bytes(rng.randrange(2_000_000, 4_000_000)))
        else:
            out.append(valid[(i + 1) % len(valid)])
    return out


def _valid_messages(home: np.ndarray) -> list[bytes]:
    """Valid CDR of every command type, some with NaN / inf / out-of-order stamps."""
    from houston.core.safety import JOINT_NAMES
    from houston.server.bus import ros_convert as rc
    from houston.server.bus.cdr import encode, msg_class

    nan = home.copy()
    nan[1] = np.nan
    inf = home.copy()
    inf[0] = np.inf
    T = np.eye(4)
    T[:3, 3] = (np.nan, 0.0, 0.0)
    String = msg_class("crtk_msgs/msg/StringStamped")
    return [
        encode(rc.joint_state_msg(JOINT_NAMES, nan, 5.0)),
        encode(rc.joint_state_msg(JOINT_NAMES, inf, -1.0)),
        encode(rc.joint_state_msg(("jaw",), np.array([np.nan]), 3.0)),
        encode(rc.pose_stamped_msg(T, 1e9, "world")),
        encode(String(header=rc.header(0.0), string="\x00" * 50)),
        encode(rc.image_msg(np.zeros((8, 8, 3), np.uint8), 0.0, "nowhere")),
    ]


def fuzz_bus(per_key: int, seed: int = 0) -> FaultResult:
    """`per_key` malformed samples on every command and query key of a node."""
    from houston.core.interfaces import OperatingState
    from houston.server.bus.client import BusConnection, BusSimControl, bus_arm
    from houston.server.bus.keys import ARM_KEYS, SIM_KEYS, Direction
    from houston.server.bus.local_rig import free_local_port
    from houston.server.bus.zenoh_session import client_bus, open_session

    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = subprocess.Popen(
        _cli("sim", "--listen", endpoint, "--camera-scale", "0.2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    bench = load_bench_config()
    bus = client_bus(endpoint)
    session = open_session(bus)
    rng = random.Random(seed)
    lower = np.array([j.lower for j in PSM_LND_DH]) - 1e-6
    upper = np.array([j.upper for j in PSM_LND_DH]) + 1e-6
    outside = sent = 0
    try:
        connection = BusConnection(session, bus)
        arms = {name: bus_arm(connection, name, bench) for name in ("PSM1", "PSM2")}
        if not all(arm.wait_connected(60) for arm in arms.values()):
            return FaultResult("bus fuzz", False, {"error": "the node did not come up"})
        valid = _valid_messages(arms["PSM1"].measured_jp())
        keys = [k.for_arm(a) for a in arms for k in ARM_KEYS if k.direction is Direction.TO_ROBOT]
        queries = [k.name for k in SIM_KEYS]
        t0 = time.monotonic()
        for key in keys + queries:
            for payload in _fuzz_payloads(rng, valid, per_key):
                if key in queries:
                    for _ in session.get(bus.key(key), payload=payload, timeout=2.0):
                        pass
                else:
                    session.put(bus.key(key), payload)
                sent += 1
                if sent % 200 == 0:
                    q = [arm.measured_jp() for arm in arms.values()]
                    outside += sum(bool(np.any((v < lower) | (v > upper))) for v in q)
        time.sleep(1.0)
        alive = node.poll() is None
        publishing = all(connection.fresh(f"{a}/measured_js") for a in arms)
        enabled = all(arm.operating_state() is OperatingState.ENABLED for arm in arms.values())
        sim = BusSimControl(connection, list(arms.values()))
        dropped = sum(d for _, d in sim.diagnostics().values()) if alive else 0
        wall = time.monotonic() - t0
    finally:
        session.close()
        node.kill()
        node.wait()
    return FaultResult(
        "bus fuzz",
        alive and publishing and enabled and outside == 0,
        {
            "samples": f"{sent} on {len(keys) + len(queries)} keys",
            "node crashes": str(0 if alive else 1),
            "still publishing": str(publishing),
            "joints outside limits": str(outside),
            "commands dropped": str(dropped),
            "wall": f"{wall:.0f} s",
        },
    )


# -------------------------------------------------------------------------------- kill -9 of writers
def _kill_at_random(
    cmd: list[str], kills: int, rng: random.Random, ready: Callable[[], bool], window_s: float
) -> int:
    """Start `cmd`, kill -9 it after a random time once `ready()` (bounded by window_s), `kills`
    times; returns how many kills landed on a running process."""
    landed = 0
    for _ in range(kills):
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        deadline = time.monotonic() + 120
        while not ready() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, window_s))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            landed += 1
        proc.wait()
    return landed


def kill_eval(kills: int, seed: int = 0) -> FaultResult:
    """kill -9 of `houston eval` at random moments, then a run to the end: every trial once."""
    from houston.server.recordings.results import RESULTS, ResultStore

    rng = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = _cli("eval", "single", "--out", str(out), "--trials", "1", "--methods", "open_loop")
        cmd += ["--record", "failures", "--workers", "2", "--configs", *map(str, range(8))]
        results = out / RESULTS
        landed = _kill_at_random(cmd, kills, rng, lambda: results.exists(), 6.0)
        final = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
        raw = [line for line in results.read_text().splitlines() if line.strip()] if results.exists() else []
        records = ResultStore(out).records()
    planned = 8 * 2  # 8 configurations, both directions
    held = final.returncode == 0 and len(records) == planned  # records: one per key
    return FaultResult(
        "kill -9 of houston eval",
        held,
        {
            "kills": f"{landed} of {kills} landed",
            "trials": f"{len(records)}/{planned} once each",
            "duplicate lines": str(len(raw) - len(records)),
        },
    )


def kill_collect(kills: int, seed: int = 0) -> FaultResult:
    """kill -9 of `houston collect` mid-write: every label has its crop, the dataset loads."""
    import cv2

    from houston.control.demos import MANIFEST, DemoDataset

    rng = random.Random(seed)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demos"
        cmd = _cli("collect", "--out", str(out), "--demos", "50", "--arms", "PSM2", "--seed", str(seed))
        manifest = out / MANIFEST
        landed = _kill_at_random(cmd, kills, rng, lambda: manifest.exists(), 4.0)
        dataset = DemoDataset(out)
        entries = dataset.entries()
        unreadable = sum(cv2.imread(str(out / e["crop"])) is None for e in entries)
        lines = (
            [line for line in manifest.read_text().splitlines() if line.strip()] if manifest.exists() else []
        )
        orphans = len(lines) - len(entries)
    return FaultResult(
        "kill -9 of houston collect",
        unreadable == 0 and len(entries) > 0,
        {
            "kills": f"{landed} of {kills} landed",
            "labels kept": str(len(entries)),
            "torn or unreadable": str(unreadable),
            "lines without a crop": str(orphans),
        },
    )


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


def child_with_arg(arg: str) -> int | None:
    """A process below this one with `arg` among its command line's arguments (None if none)."""
    needle = b"\0" + arg.encode() + b"\0"
    for pid in sorted(descendants(os.getpid()) - {os.getpid()}):
        try:
            if needle in b"\0" + Path(f"/proc/{pid}/cmdline").read_bytes():
                return pid
        except OSError:
            continue
    return None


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
        cmd = _cli("console", "--port", str(port), "--demos", str(out), "--method", "open_loop")
        presser = ArrowPresser(port, lambda: child_with_arg(str(out)))

        def labelling() -> bool:
            pid = child_with_arg(str(out))
            return pid is not None and presser.labelling == pid

        t0 = time.monotonic()
        try:
            landed = _kill_at_random(cmd, kills, rng, labelling, LABEL_KILL_WINDOW_S)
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


# --------------------------------------------------------------------------------------- websocket
# How `houston` prints log records on stderr (server/cli.py, main).
CLI_LOG_FORMAT = "%(levelname)s %(name)s: %(message)s"


class StderrCapture:
    """From its making until `stop()`: what this process writes to sys.stderr and every log
    record as `houston` would print it on stderr (tracebacks included)."""

    def __init__(self) -> None:
        self._text = io.StringIO()
        self._handler = logging.StreamHandler(self._text)
        self._handler.setFormatter(logging.Formatter(CLI_LOG_FORMAT))
        logging.getLogger().addHandler(self._handler)
        self._redirect = contextlib.redirect_stderr(self._text)
        self._redirect.__enter__()

    def stop(self) -> str:
        """Stop capturing; the text captured."""
        self._redirect.__exit__(None, None, None)
        logging.getLogger().removeHandler(self._handler)
        return self._text.getvalue()


def undecodable_messages(input_uuid: str) -> list[bytes | str]:
    """Websocket messages no viser client sends, one of each kind: random bytes, truncated
    msgpack, msgpack that is no viser message (an unknown type, not a map), a text frame, a
    viser message short of fields, an update of the GUI input `input_uuid` to a value of the
    wrong kind."""
    import msgspec

    encode = msgspec.msgpack.encode
    return [
        np.random.default_rng(0).bytes(300),
        b"\x81\xa0",
        encode({"type": "NoSuchMessage"}),
        encode([1, 2, 3]),
        "a text frame",
        encode({"type": "ScenePointerMessage", "event_type": "click"}),
        encode({"type": "GuiUpdateMessage", "uuid": input_uuid, "updates": {"value": "seven"}}),
    ]


def websocket_abuse(flood: int) -> FaultResult:
    """Two browsers contend for control; undecodable messages (each kind on its own connection)
    and a flood of garbage; one browser leaves. The console's stderr meanwhile must hold no
    traceback."""
    import asyncio
    import gc

    import viser
    import websockets
    from websockets.typing import Subprotocol

    from houston.server.bus.local_rig import free_local_port
    from houston.server.console.app import ConsoleApp, ShareRefused
    from houston.server.console.driver import ConsoleDriver
    from houston.server.console.headless import ConsoleConfig, HeadlessConsole
    from houston.sim.rig import sim_rig
    from houston.sim.world import SimWorld

    world = SimWorld(load_bench_config().with_camera_scale(0.2))
    world.reset(0)
    with tempfile.TemporaryDirectory() as tmp:
        session = HeadlessConsole(
            sim_rig(world), ConsoleConfig(method="open_loop", demos=Path(tmp) / "demos")
        )
        stderr = StderrCapture()
        app = ConsoleApp(session, port=free_local_port())
        ignored_before = app.ws_guard.ignored
        try:
            first, second = ConsoleDriver(app.url), ConsoleDriver(app.url)
            first.click("Take control")
            first.wait_for_text("control: browser")
            holder = app.lock.holder
            second.click("Take control")
            time.sleep(0.5)
            one_operator = app.lock.holder == holder
            try:
                app.server.request_share_url()
                share_refused = False
            except ShareRefused:
                share_refused = True

            undecodable = undecodable_messages(first.element("Configuration")["uuid"])
            protocol = [Subprotocol(f"viser-v{viser.__version__}")]

            async def one_each() -> None:
                for message in undecodable:
                    try:
                        async with websockets.connect(
                            app.url.replace("http://", "ws://"), subprotocols=protocol, max_size=None
                        ) as ws:
                            await ws.send(message)
                            await asyncio.sleep(0.2)
                    except (OSError, websockets.WebSocketException):
                        pass  # the console closes a connection whose message it cannot decode

            asyncio.run(one_each())

            async def abuse() -> None:
                async with websockets.connect(
                    app.url.replace("http://", "ws://"), subprotocols=protocol
                ) as ws:
                    rng = np.random.default_rng(0)
                    for i in range(flood):
                        await ws.send(rng.bytes(int(rng.integers(1, 2000))) if i % 2 else b"\x81\xa0")

            try:
                asyncio.run(abuse())
            except (OSError, websockets.WebSocketException):
                pass  # the console may close a connection that sends garbage
            first.close()
            time.sleep(1.0)
            released = app.lock.holder is None
            third = ConsoleDriver(app.url)
            third.wait_for_text("control: nobody")
            serving = True
            third.close()
            second.close()
        finally:
            session.close()
            app.close()
            world.close()
            gc.collect()  # a failed task nobody awaited is reported when it is collected
            tracebacks = stderr.stop().count("Traceback (most recent call last)")
    ignored = app.ws_guard.ignored - ignored_before
    return FaultResult(
        "console websocket",
        one_operator and released and serving and share_refused and tracebacks == 0,
        {
            "contending browsers": "one operator" if one_operator else "two",
            "share link": "refused" if share_refused else "**opened**",
            "undecodable messages": f"{len(undecodable)} kinds, {ignored} ignored",
            "garbage messages": str(flood),
            "control released on leaving": str(released),
            "still serving": str(serving),
            "tracebacks on stderr": str(tracebacks),
        },
    )


# ------------------------------------------------------------------------------------------- soak
def _rss_mb() -> float:
    """This process's resident memory (MB)."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


# Handovers before the soak's memory baseline: models, caches and buffers fill up first.
SOAK_WARMUP = 5


def soak(handovers: int, realtime_factor: float = 1.0) -> FaultResult:
    """`handovers` consecutive Reset + Full handover in one console session over the bus (its web
    server running; the node at `realtime_factor`, 1 as on a robot): memory growth after the
    warm-up, and any failure that is not a scored outcome (an error instead of a verdict)."""
    from houston.server.bus.local_rig import free_local_port, local_sim_rig
    from houston.server.console.app import ConsoleApp
    from houston.server.console.headless import ConsoleConfig, HeadlessConsole
    from houston.sim.configurations import N_CONFIGURATIONS

    bus_rig = local_sim_rig(load_bench_config(), realtime_factor)
    with tempfile.TemporaryDirectory() as tmp:
        session = HeadlessConsole(bus_rig.rig, ConsoleConfig(demos=Path(tmp) / "demos"))
        app = ConsoleApp(session, port=free_local_port())
        done = errors = 0
        baseline = peak = _rss_mb()
        t0 = time.monotonic()
        try:
            for i in range(handovers):
                giver = ("PSM1", "PSM2")[(i // N_CONFIGURATIONS) % 2]
                session.reset(i % N_CONFIGURATIONS, giver=giver)
                session.worker.wait_idle(120)
                session.handover()
                session.worker.wait_idle(600)
                message = session.status().message
                done += message == "handover 1/1: done"
                errors += not message.startswith("handover 1/1: ")  # a job error, not a verdict
                if i + 1 == min(SOAK_WARMUP, handovers):
                    baseline = _rss_mb()
                peak = max(peak, _rss_mb())
        finally:
            session.close()
            app.close()
            bus_rig.close()
    growth = peak - baseline
    return FaultResult(
        "soak",
        errors == 0 and growth <= 50.0,
        {
            "handovers": f"{done}/{handovers} succeeded",
            "errors (not scored)": str(errors),
            "memory growth after warm-up": f"{growth:.0f} MB",
            "wall": f"{(time.monotonic() - t0) / 60:.0f} min",
        },
    )


# ------------------------------------------------------------------------ the node dies under a console
def read_until(proc: subprocess.Popen, text: str, timeout_s: float) -> str:
    """The process's output up to and including the first line holding `text` (all of it if
    the process ends first; what came if the time runs out)."""
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.stdout is not None:
        line = proc.stdout.readline()
        lines.append(line)
        if text in line or proc.poll() is not None:
            break
    return "".join(lines)


def _line_with(proc: subprocess.Popen, text: str, timeout_s: float) -> str:
    """The first line of the process's stdout holding `text` ("" if it ended or the time ran out)."""
    last = read_until(proc, text, timeout_s).splitlines()[-1:]
    return last[0] if last and text in last[0] else ""


def node_pid(console_pid: int) -> int | None:
    """The simulator node below a console process (None if there is none)."""
    for pid in sorted(descendants(console_pid) - {console_pid}):
        try:
            if b"sim\0--listen" in Path(f"/proc/{pid}/cmdline").read_bytes():
                return pid
        except OSError:
            continue
    return None


def kill_node_under_console(during_handover_s: float = 3.0) -> FaultResult:
    """kill -9 of the simulator node while the console runs a full handover: the arms read lost,
    Stop works, the console starts the node again and Reset carries on."""
    from houston.server.console.driver import ConsoleClientError, ConsoleDriver

    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_DATA_HOME=tmp)
        proc = subprocess.Popen(
            _cli("console", "--port", "0"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        figures: dict[str, str] = {}
        held = False
        try:
            ready = _line_with(proc, "HOUSTON console on", 120)
            client = ConsoleDriver(ready.split(" on ", 1)[1].split()[0])
            try:
                client.click("Take control")
                client.wait_for_text("PSM2 ENABLED", timeout_s=30)
                client.click("Full handover")
                time.sleep(during_handover_s)
                node = node_pid(proc.pid)
                if node is None:
                    return FaultResult("kill -9 of the simulator node", False, {"error": "no node found"})
                os.kill(node, signal.SIGKILL)
                killed = time.monotonic()
                client.wait_for_text("DISABLED", timeout_s=10)
                figures["arms shown lost after"] = f"{time.monotonic() - killed:.2f} s"
                client.click("Stop")
                client.wait_for_text("stop requested", timeout_s=10)
                figures["stop"] = "works"
                restarted = bool(_line_with(proc, "starting it again", 30))
                client.wait_for_text("PSM1 ENABLED · PSM2 ENABLED", timeout_s=60)
                figures["node back after"] = f"{time.monotonic() - killed:.1f} s"
                client.wait_for(lambda: any(m.startswith("**idle**") for m in client.markdown()), "idle", 60)
                client.set("Configuration", 3)
                client.click("Reset")
                client.wait_for_text("reset to configuration 3", timeout_s=60)
                figures["reset afterwards"] = "works"
                held = restarted and node_pid(proc.pid) not in (None, node)
            except ConsoleClientError as exc:
                figures["error"] = str(exc)
            finally:
                client.close()
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
    return FaultResult("kill -9 of the simulator node", held, figures)


# ---------------------------------------------------------------------------------------- security
def listening(pids: set[int]) -> list[str]:
    """Local addresses (ip:port) of TCP sockets in LISTEN owned by `pids` (from /proc)."""
    inodes: set[str] = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if cols[3] != "0A" or cols[9] not in inodes:  # 0A: LISTEN
                continue
            address, port = cols[1].split(":")
            found.append(f"{proc_net_ip(address, width)}:{int(port, 16)}")
    return found


def is_loopback(address: str) -> bool:
    """Whether "ip:port" (as `listening` gives it) is a loopback address, IPv4-mapped included."""
    ip = ipaddress.ip_address(address.rsplit(":", 1)[0])
    mapped = ip.ipv4_mapped if isinstance(ip, ipaddress.IPv6Address) else None
    return (mapped or ip).is_loopback


def proc_net_ip(hex_address: str, width: int) -> str:
    """An address as /proc/net/tcp (width 8) or tcp6 (width 32) writes it, in the usual form."""
    raw = bytes.fromhex(hex_address)
    if width == 8:
        return ".".join(str(b) for b in raw[::-1])
    words = [raw[i : i + 4][::-1] for i in range(0, 16, 4)]  # /proc/net/tcp6: four host-order words
    return str(ipaddress.IPv6Address(b"".join(words)))


def alive(pid: int) -> bool:
    """Whether process `pid` exists and is not a zombie (from /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def descendants(pid: int) -> set[int]:
    """`pid` and every process below it (from /proc)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                parents[int(entry)] = int(
                    Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1]
                )
            except OSError:
                continue
    found, todo = {pid}, [pid]
    while todo:
        parent = todo.pop()
        children = [p for p, pp in parents.items() if pp == parent]
        found.update(children)
        todo += children
    return found


def loopback_only() -> FaultResult:
    """`houston console` and everything it starts listen on loopback addresses only."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_DATA_HOME=tmp)
        proc = subprocess.Popen(
            _cli("console", "--port", "0"),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        try:
            read_until(proc, "HOUSTON console on", 120)
            time.sleep(1.0)
            addresses = listening(descendants(proc.pid))
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
    loopback = [a for a in addresses if is_loopback(a)]
    return FaultResult(
        "security defaults",
        bool(addresses) and len(loopback) == len(addresses),
        {"listening": ", ".join(addresses) or "nothing", "non-loopback": str(len(addresses) - len(loopback))},
    )


# ----------------------------------------------------------------------------------------- the table
def bench_faults(config: FaultConfig) -> list[FaultResult]:
    """Every case, in order."""

    return [
        fuzz_bus(config.fuzz_per_key, config.seed),
        kill_eval(config.eval_kills, config.seed),
        kill_collect(config.collect_kills, config.seed),
        *([kill_labeller(config.labeller_kills, config.seed)] if config.labeller_kills else []),
        websocket_abuse(config.flood_messages),
        kill_node_under_console(),
        loopback_only(),
        bad_input_case(),
        *([soak(config.soak_handovers)] if config.soak_handovers else []),
    ]


def faults_markdown(results: list[FaultResult]) -> list[str]:
    """The table: case, held or not, figures."""
    lines = ["| case | held | figures |", "|---|---|---|"]
    for r in results:
        figures = "; ".join(f"{k}: {v}" for k, v in r.figures.items())
        lines.append(f"| {r.name} | {'yes' if r.passed else '**no**'} | {figures} |")
    return lines
