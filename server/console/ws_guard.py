"""The console's guard on what browsers send over the websocket.

A message no viser client sends (random bytes, msgpack that is not a viser message, a text
frame, a viser message with values of the wrong kind) makes viser raise while it takes the
message in: its decoding loop fails, and the websockets library logs "connection handler
failed" with a traceback and closes that connection; or the task that applies a decoded
message fails, and asyncio logs "Task exception was never retrieved" with a traceback. Either
way nothing of the console runs and nothing changes but that one connection. A connection that
never becomes a websocket (a port check's bare TCP connect, an HTTP request the websockets
library cannot parse) makes it log "opening handshake failed" with a traceback the same way.
The guard, a logging filter on those two loggers, drops such records and reports them instead in
one short line per kind, at most one every REPORT_EVERY_S ("console: ignored N undecodable
websocket messages", "console: closed N malformed connections"). A failure with any of our code
on its traceback (a bug in a console callback) is left alone.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import traceback
from dataclasses import dataclass
from types import TracebackType

from websockets.exceptions import InvalidHandshake

__all__ = [
    "GUARDED_LOGGERS",
    "REASON_CHARS",
    "REPORT_EVERY_S",
    "VISER_INTAKE",
    "UndecodableMessages",
    "from_viser_intake",
    "install_ws_guard",
    "malformed_connection",
]

log = logging.getLogger(__name__)

# The loggers that report a failure of viser taking a message in: websockets' server (its
# connection handler raised) and asyncio (a task nobody awaited raised).
GUARDED_LOGGERS = ("websockets.server", "asyncio")
# viser's functions that take a client's message in: the loop decoding each websocket message,
# and the task applying a decoded one.
VISER_INTAKE = ("_message_consumer", "_handle_incoming_message")
# At most one report line per this many seconds (the first at once, the rest counted into the next).
REPORT_EVERY_S = 10.0
# Longest reason (characters) quoted from the last ignored message's error.
REASON_CHARS = 80


def malformed_connection(error: BaseException | None) -> bool:
    """Whether `error` is a connection that never became a websocket: the opening handshake
    failed (no valid HTTP request: a bare TCP connect, garbage, a closed stream)."""
    return isinstance(error, InvalidHandshake)


def from_viser_intake(tb: TracebackType | None) -> bool:
    """Whether a traceback passes through viser taking a client's message in and through none
    of HOUSTON's code (a failure there is a bug of ours, not a bad message)."""
    intake = any(
        frame.f_globals.get("__name__", "").startswith("viser.") and frame.f_code.co_name in VISER_INTAKE
        for frame, _ in traceback.walk_tb(tb)
    )
    return intake and not _through_houston(tb)


@dataclass
class _Tally:
    """Records of one kind dropped since the last report, and the last one's reason."""

    what: str  # the report's words, "%d" for the count: "undecodable websocket message%s"
    unreported: int = 0
    reason: str = ""
    reported_at: float = -math.inf


class UndecodableMessages(logging.Filter):
    """Drops the records of messages viser could not take in and of connections that never became
    websockets; logs their count on this module's logger, one line per kind at most every
    `every_s` seconds (the first at once). `ignored`: messages dropped since it was made,
    `malformed`: connections."""

    def __init__(self, every_s: float = REPORT_EVERY_S) -> None:
        super().__init__()
        self.every_s = every_s
        self.ignored = 0
        self.malformed = 0
        self._messages = _Tally("ignored %d undecodable websocket message%s")
        self._connections = _Tally("closed %d malformed connection%s")
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        exc_info = record.exc_info
        if not exc_info or exc_info[1] is None:
            return True
        error = exc_info[1]
        if from_viser_intake(exc_info[2]):
            tally = self._messages
        elif malformed_connection(error) and not _through_houston(exc_info[2]):
            tally = self._connections
        else:
            return True
        cause = error.__cause__ if isinstance(error, InvalidHandshake) and error.__cause__ else error
        with self._lock:
            if tally is self._messages:
                self.ignored += 1
            else:
                self.malformed += 1
            tally.unreported += 1
            tally.reason = f"{type(cause).__name__}: {cause}"[:REASON_CHARS]
            due = time.monotonic() - tally.reported_at >= self.every_s
        if due:
            self._report(tally)
        return False

    def report(self) -> None:
        """Log the counts not yet reported, if any (one line per kind)."""
        for tally in (self._messages, self._connections):
            self._report(tally)

    def _report(self, tally: _Tally) -> None:
        with self._lock:
            count, reason = tally.unreported, tally.reason
            tally.unreported = 0
            tally.reported_at = time.monotonic()
        if count:
            words = tally.what % (count, "" if count == 1 else "s")
            log.warning("console: %s (last: %s)", words, reason)


def _through_houston(tb: TracebackType | None) -> bool:
    return any(
        frame.f_globals.get("__name__", "").startswith("houston.") for frame, _ in traceback.walk_tb(tb)
    )


_installed: UndecodableMessages | None = None
_install_lock = threading.Lock()


def install_ws_guard() -> UndecodableMessages:
    """Put the guard on GUARDED_LOGGERS (once per process; later calls return the same one)."""
    global _installed
    with _install_lock:
        if _installed is None:
            _installed = UndecodableMessages()
            for name in GUARDED_LOGGERS:
                logging.getLogger(name).addFilter(_installed)
        return _installed
