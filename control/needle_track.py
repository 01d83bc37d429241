"""The last needle estimate an arm's jaws were seen holding, carried along by its encoders.

A needle held in a giver's jaws moves with the jaws, so an estimate seen a moment ago, moved by
the tool's motion since (measured poses, whose error changes little over a small motion), is
still a good estimate when the view of now is marginal (19 RANSAC inliers instead of 20). The
controller uses it only for the grasp, after positioning; the servos keep needing fresh views.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from houston.control.needle_observer import Observer
from houston.core.interfaces import Arm
from houston.core.needle_state import MIN_INLIERS, NeedleState
from houston.core.transforms import inv_T

__all__ = ["TrackingObserver", "seen"]


def seen(state: NeedleState) -> bool:
    """Whether a state is a full estimate: found, with a tip and at least `MIN_INLIERS`."""
    return state.found and state.inliers >= MIN_INLIERS and state.tip is not None


class TrackingObserver:
    """An observer that remembers, per arm, the last state it saw in full and the arm's
    measured pose (T_world_tool) at that moment."""

    def __init__(self, observer: Observer) -> None:
        self.observer = observer
        self.radius_m = observer.radius_m
        self._last: dict[str, tuple[NeedleState, np.ndarray]] = {}

    def observe(self, holder: Arm) -> NeedleState:
        state = self.observer.observe(holder)
        if seen(state):
            self._last[holder.name] = (state, holder.measured_cp())
        return state

    def forget(self) -> None:
        """Drop every remembered state (a new handover, a new needle pose)."""
        self._last.clear()

    def carried(self, holder: Arm) -> NeedleState | None:
        """The last full state seen in `holder`'s jaws, moved by the tool's measured motion
        since (world frame), with a reason saying so; None if there is none."""
        if holder.name not in self._last:
            return None
        state, T_then = self._last[holder.name]
        moved = state.transformed(holder.measured_cp() @ inv_T(T_then), "world")
        return replace(moved, reason="carried by the encoders from the last full view")
