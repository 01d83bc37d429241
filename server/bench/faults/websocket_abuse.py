"""The fault suite's abuse of the console's websocket: two browsers contend for control,
undecodable messages (each kind on its own connection) and a flood of garbage, one browser
leaves, a share link is asked for. It must hold: one operator at a time, control released when
its browser leaves, the console still serving, share links refused, no traceback on stderr."""

from __future__ import annotations

import contextlib
import io
import logging
import tempfile
import time
from pathlib import Path

import numpy as np

from houston.core.bench import load_bench_config
from houston.server.bench.fault_case import FaultResult

__all__ = ["CLI_LOG_FORMAT", "StderrCapture", "undecodable_messages", "websocket_abuse"]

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
    from houston.server.console.app import ConsoleApp
    from houston.server.console.console_config import ConsoleConfig
    from houston.server.console.control_lock import ShareRefused
    from houston.server.console.driver import ConsoleDriver
    from houston.server.console.headless import HeadlessConsole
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
