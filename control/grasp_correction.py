"""The grasp correction the handover loop plugs in (`GraspCorrection`): what moves the
receiver's jaws from images before they close. `OpenLoop`, no correction, is the paper's Open
Loop baseline; the learned x/y policies (`houston.control.grasp_policy`) plug in the same way."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from houston.core.interfaces import Arm

__all__ = ["GraspCorrection", "OpenLoop"]


class GraspCorrection(Protocol):
    """Refines the receiver's grasp position from images before it closes (or does nothing):
    `correct` above the wire, `refine` at the grasp height after the descent;
    `on_step(axis, iteration, step_m)` is called before each corrective step (a learned one also
    with 0.0 for a vote its ensemble was unsure of)."""

    on_step: Callable[[str, int, float], None] | None

    def correct(self, receiver: Arm) -> None: ...

    def refine(self, receiver: Arm) -> None: ...


class OpenLoop:
    """No correction: the paper's Open Loop baseline."""

    on_step: Callable[[str, int, float], None] | None = None

    def correct(self, receiver: Arm) -> None:
        return None

    def refine(self, receiver: Arm) -> None:
        return None
