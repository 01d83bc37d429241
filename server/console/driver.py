"""The console driver: drives a running `houston console` over its websocket as a
browser would (press buttons, set inputs, read the status text), without a browser. For tests
and for scripts that supervise trials headless."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Callable
from typing import Any

import msgspec
import viser
import websockets
import zstandard
from viser import _messages as messages
from websockets.typing import Subprotocol

from houston.core.errors import HoustonError

__all__ = ["ConsoleClientError", "ConsoleDriver", "decode_frame"]


class ConsoleClientError(HoustonError):
    """The console did not show what the script waited for, or has no such control."""


def decode_frame(raw: bytes) -> list[dict[str, Any]]:
    """The messages of one server-to-client websocket frame (zstd msgpack + binary tail)."""
    inner_len = int.from_bytes(raw[:8], "little")
    compressed_len = int.from_bytes(raw[8:16], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed_len], max_output_size=inner_len)
    return list(msgspec.msgpack.decode(inner)["messages"])


class ConsoleDriver:
    """One websocket client; GUI elements are found by their label."""

    def __init__(self, url: str, timeout_s: float = 10.0) -> None:
        # ws:// or wss:// (a console behind TLS); a printed sign-in URL's ?token= goes along
        self.url = url.replace("https://", "wss://", 1).replace("http://", "ws://", 1)
        self._elements: dict[str, dict[str, Any]] = {}  # by uuid, in the order they arrived
        self._lock = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._connected = threading.Event()
        self._closed = False
        self._thread = threading.Thread(target=self._loop.run_forever, daemon=True)
        self._thread.start()
        self._ws: Any = None
        self._failure = ""
        asyncio.run_coroutine_threadsafe(self._connect_and_run(), self._loop)
        if not self._connected.wait(timeout_s):
            raise ConsoleClientError(
                f"cannot connect to the console at {url}: {self._failure or 'no answer'}"
            )
        if self._failure:
            raise ConsoleClientError(f"cannot connect to the console at {url}: {self._failure}")

    async def _connect_and_run(self) -> None:
        try:
            await self._run()
        except (OSError, websockets.WebSocketException) as exc:
            self._failure = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
            self._connected.set()  # wake the constructor: it raises with the reason

    async def _run(self) -> None:
        async with websockets.connect(
            self.url, subprotocols=[Subprotocol(f"viser-v{viser.__version__}")], max_size=None
        ) as ws:
            self._ws = ws
            camera = messages.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0),
                position=(0.0, -0.3, 0.3),
                fov=1.0,
                near=0.01,
                far=10.0,
                image_height=480,
                image_width=640,
                look_at=(0.0, 0.0, 0.0),
                up_direction=(0.0, 0.0, 1.0),
            )
            await ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
            self._connected.set()
            while not self._closed:
                try:
                    raw = await ws.recv()
                except websockets.ConnectionClosed:
                    return
                if isinstance(raw, bytes):
                    self._apply(decode_frame(raw))

    def _apply(self, frame: list[dict[str, Any]]) -> None:
        with self._lock:
            by_uuid = self._elements
            for msg in frame:
                kind = msg.get("type", "")
                if kind.startswith("Gui") and kind.endswith("Message") and "props" in msg and "uuid" in msg:
                    element = {"uuid": msg["uuid"], "type": kind, "value": msg.get("value"), **msg["props"]}
                    element["_first_label"] = element.get("label") or msg["uuid"]
                    by_uuid.pop(msg["uuid"], None)
                    by_uuid[msg["uuid"]] = element
                elif kind == "GuiUpdateMessage" and msg.get("uuid") in by_uuid:
                    by_uuid[msg["uuid"]].update(msg["updates"])
                elif kind == "GuiRemoveMessage" and msg.get("uuid") in by_uuid:
                    by_uuid[msg["uuid"]]["removed"] = True

    def _labelled(self, label: str) -> dict[str, Any] | None:
        # By the label an element has now (a button relabelled after this client joined is
        # found by its new label), else by the one it arrived with (a script presses the button
        # it saw, as a person would, though it was relabelled since); the newest of those that
        # share it. The caller holds the lock.
        now = [e for e in self._elements.values() if (e.get("label") or e["uuid"]) == label]
        first = [e for e in self._elements.values() if e["_first_label"] == label]
        found = now or first
        return found[-1] if found else None

    def has(self, label: str) -> bool:
        """Whether the page has arrived at an element with this label."""
        with self._lock:
            return self._labelled(label) is not None

    def element(self, label: str) -> dict[str, Any]:
        """The current state of a GUI element (uuid, value, props) by its current label."""
        with self._lock:
            element = self._labelled(label)
            if element is None:
                raise ConsoleClientError(f"the console has no control labelled {label!r}")
            return dict(element)

    def markdown(self) -> list[str]:
        """The text of every markdown element."""
        with self._lock:
            return [e["_markdown"] for e in self._elements.values() if "_markdown" in e]

    def _send(self, message: messages.Message) -> None:
        payload = msgspec.msgpack.encode(message.as_serializable_dict())
        asyncio.run_coroutine_threadsafe(self._ws.send(payload), self._loop).result(5.0)

    def _uuid(self, label: str, timeout_s: float = 30.0) -> str:
        self.wait_for(lambda: bool(self.element(label)), f"a control labelled {label!r}", timeout_s)
        return str(self.element(label)["uuid"])

    def click(self, label: str, value: Any = True) -> None:
        """Press a button (or pick an option of a button group with `value`)."""
        self._send(messages.GuiUpdateMessage(self._uuid(label), {"value": value}))

    def set(self, label: str, value: Any) -> None:
        """Set an input (number, dropdown, ...); the server echoes it to the other browsers only."""
        self._send(messages.GuiUpdateMessage(self._uuid(label), {"value": value}))
        with self._lock:
            element = self._labelled(label)
            if element is not None:
                element["value"] = value

    def wait_for(self, predicate: Callable[[], bool], what: str, timeout_s: float = 30.0) -> None:
        """Poll until `predicate()` holds; raises ConsoleClientError naming `what` otherwise."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                if predicate():
                    return
            except ConsoleClientError:
                pass
            time.sleep(0.05)
        raise ConsoleClientError(f"timed out waiting for {what}")

    def wait_for_text(self, text: str, timeout_s: float = 30.0) -> None:
        """Wait until some markdown element contains `text`."""
        self.wait_for(lambda: any(text in m for m in self.markdown()), f"text {text!r}", timeout_s)

    def close(self) -> None:
        self._closed = True
        if self._ws is not None:
            asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop).result(5.0)
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(timeout=5.0)
