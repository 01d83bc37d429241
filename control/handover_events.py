"""What the handover loop reports: an event for each step (`HandoverEvent`, for the console and
the recorder) and the outcome of each handover (`HandoverResult`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HandoverEvent", "HandoverResult"]


@dataclass(frozen=True)
class HandoverEvent:
    """One event for the console and the recorder: phase, arm, servo iteration, update size
    (rad or m), RANSAC inliers, text, and the target of this step where it has one
    (T_world_target: the receiver's approach pose, or the needle pose handover positioning aims
    for); the approach also carries the planned grasp point (p_world_grasp, m: the point on the
    perceived wire where the middle of the receiver's jaws is aimed, before any correction)."""

    phase: str
    arm: str
    iteration: int = 0
    update_size: float = float("nan")
    inliers: int = 0
    text: str = ""
    T_world_target: np.ndarray | None = None
    p_world_grasp: np.ndarray | None = None


@dataclass(frozen=True)
class HandoverResult:
    """Outcome of one handover as the controller perceives it."""

    giver: str
    receiver: str
    success: bool
    phase: str
    reason: str = ""
