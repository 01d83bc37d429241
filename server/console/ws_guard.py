"""The console's guard on what browsers send over the websocket.

A message no viser client sends (random bytes, msgpack that is not a viser message, a text
frame, a viser message with values of the wrong kind) makes viser raise while it takes the
message in: its decoding loop fails, and the websockets library logs "connection handler
failed" with a traceback and closes that connection; or the task that applies a decoded
message fails, and asyncio logs "Task exception was never retrieved" with a traceback. Either
way nothing of the console runs and nothing changes but that one connection. The guard, a
logging filter on those two loggers, drops such records and reports them instead in one short
line, at most one every REPORT_EVERY_S ("console: ignored N undecodable websocket messages").
A failure with any of our code on its traceback (a bug in a console callback) is left alone.
"""

from __future__ import annotations

import logging
import math
import threading
import time
import traceback
from types import TracebackType

__all__ = [
    "GUARDED_LOGGERS",
    "REASON_CHARS",
    "REPORT_EVERY_S",
    "VISER_INTAKE",
    "UndecodableMessages",
    "from_viser_intake",
    "install_ws_guard",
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


def from_viser_intake(tb: TracebackType | None) -> bool:
    """Whether a traceback passes through viser taking a client's message in and through none
    of HOUSTON's code (a failure there is a bug of ours, not a bad message)."""
    modules = [
        (frame.f_globals.get("__name__", ""), frame.f_code.co_name) for frame, _ in traceback.walk_tb(tb)
    ]
    intake = any(m.startswith("viser.") and name in VISER_INTAKE for m, name in modules)
    return intake and not any(m.startswith("houston.") for m, _ in modules)


class UndecodableMessages(logging.Filter):
    """Drops the records of messages viser could not take in; logs their count on this module's
    logger, at most one line every `every_s` seconds (the first at once). `ignored`: how many
    were dropped since it was made."""

    def __init__(self, every_s: float = REPORT_EVERY_S) -> None:
        super().__init__()
        self.every_s = every_s
        self.ignored = 0
        self._unreported = 0
        self._reason = ""
        self._reported_at = -math.inf
        self._lock = threading.Lock()

    def filter(self, record: logging.LogRecord) -> bool:
        exc_info = record.exc_info
        if not exc_info or exc_info[1] is None or not from_viser_intake(exc_info[2]):
            return True
        error = exc_info[1]
        with self._lock:
            self.ignored += 1
            self._unreported += 1
            self._reason = f"{type(error).__name__}: {error}"[:REASON_CHARS]
            due = time.monotonic() - self._reported_at >= self.every_s
        if due:
            self.report()
        return False

    def report(self) -> None:
        """Log the count not yet reported, if any (one line)."""
        with self._lock:
            count, reason = self._unreported, self._reason
            self._unreported = 0
            self._reported_at = time.monotonic()
        if count:
            plural = "" if count == 1 else "s"
            log.warning(
                "console: ignored %d undecodable websocket message%s (last: %s)", count, plural, reason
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
