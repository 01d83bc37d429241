"""The stop request: set from any thread (a console button, a script), it halts motion at once.

Arms wrapped in `StoppableArm` refuse new commands once stop is requested, and a wait in
progress returns within `poll_s` (robot seconds), holds the arm and raises `Stopped`.
"""

from __future__ import annotations

import threading

import numpy as np

from houston.core.errors import Stopped
from houston.core.interfaces import Arm, ArmWrapper, CommandResult

__all__ = ["StopSignal", "StoppableArm"]


class StopSignal:
    """A latch: `request()` from any thread; `clear()` before the next run."""

    def __init__(self) -> None:
        self._event = threading.Event()

    def request(self) -> None:
        self._event.set()

    def clear(self) -> None:
        self._event.clear()

    @property
    def requested(self) -> bool:
        return self._event.is_set()

    def check(self) -> None:
        """Raise `Stopped` if a stop was requested."""
        if self._event.is_set():
            raise Stopped("stop requested")


class StoppableArm(ArmWrapper):
    """An arm whose commands and waits honour a stop signal; state queries pass through."""

    def __init__(self, arm: Arm, signal: StopSignal, poll_s: float = 0.05) -> None:
        super().__init__(arm)
        self.signal = signal
        self.poll_s = poll_s

    def _halt(self) -> None:
        self._arm.hold()
        raise Stopped(f"{self._arm.name}: stop requested, holding")

    def _command(self) -> None:
        if self.signal.requested:
            self._halt()

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        self._command()
        return self._arm.servo_jp(q)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        self._command()
        return self._arm.move_jp(q)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        self._command()
        return self._arm.servo_cp(T_world_tool)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        self._command()
        return self._arm.move_cp(T_world_tool)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        self._command()
        return self._arm.jaw_move(angle_rad)

    def wait(self, timeout_s: float = 10.0) -> bool:
        """Wait in slices of `poll_s`, halting as soon as a stop is requested."""
        waited = 0.0
        while True:
            if self.signal.requested:
                self._halt()
            step = min(self.poll_s, timeout_s - waited)
            if self._arm.wait(max(step, 0.0)):
                return True
            waited += step
            if waited >= timeout_s:
                return False
