"""The console's control worker: the operator's actions run one at a time on one thread, so a
button press never blocks the browser and two actions never drive the arms at once."""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable

from houston.core.errors import HoustonError

__all__ = ["Busy", "ControlWorker"]

log = logging.getLogger(__name__)


class Busy(HoustonError):
    """Another action is running; it must finish (or be stopped) first."""


class ControlWorker:
    """Runs submitted jobs in order on one daemon thread. `on_done(name, error)` is called after
    each job (error None on success) so failures surface as notifications, not tracebacks."""

    def __init__(self, on_done: Callable[[str, BaseException | None], None] | None = None) -> None:
        self._jobs: queue.Queue[tuple[str, Callable[[], object]] | None] = queue.Queue()
        self._lock = threading.Lock()
        self._running: str | None = None
        self._idle = threading.Event()
        self._idle.set()
        self._on_done = on_done
        self._thread = threading.Thread(target=self._loop, name="houston-control", daemon=True)
        self._thread.start()

    @property
    def running(self) -> str | None:
        """The name of the job in progress (or queued), None when idle."""
        with self._lock:
            return self._running

    def submit(self, name: str, fn: Callable[[], object]) -> None:
        """Queue a job; raises Busy while another one is running."""
        with self._lock:
            if self._running is not None:
                raise Busy(f"{self._running} is running; stop it or wait")
            self._running = name
            self._idle.clear()
        self._jobs.put((name, fn))

    def wait_idle(self, timeout_s: float | None = None) -> bool:
        """Block until no job runs; False on timeout."""
        return self._idle.wait(timeout_s)

    def close(self, timeout_s: float = 5.0) -> None:
        """Ask the thread to end after its job; wait at most `timeout_s`."""
        self._jobs.put(None)
        self._thread.join(timeout=timeout_s)

    def _loop(self) -> None:
        while (job := self._jobs.get()) is not None:
            name, fn = job
            error: BaseException | None = None
            try:
                fn()
            except Exception as exc:  # every failure of an action becomes a notification
                log.warning("%s failed: %s", name, exc)
                error = exc
            if self._on_done is not None:
                try:
                    self._on_done(name, error)
                except Exception:  # a broken listener must not kill the worker
                    log.exception("on_done listener failed")
            with self._lock:
                self._running = None
                self._idle.set()
