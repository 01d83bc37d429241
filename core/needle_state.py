"""`NeedleState`: what perception says about the needle, in one camera's optical frame."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["MIN_INLIERS", "NeedleState"]

MIN_INLIERS = 20
"""RANSAC inliers (points on the fitted circle) below which the needle counts as not seen: the
paper's n_thresh. Perception reports no needle below it; the controller acts on none below it."""


@dataclass(frozen=True)
class NeedleState:
    """Centre `c_p`, unit normal `c_n` (pointing toward the camera) and tip `c_t` of the needle
    (m, frame `frame_id`), RANSAC inlier and point counts, a confidence in 0..1, and the point
    cloud (N, 3) with its inlier mask (N,). `found` is False with a `reason` when no needle was
    seen; then no pose is given."""

    found: bool
    reason: str = ""
    center: np.ndarray | None = None
    normal: np.ndarray | None = None
    tip: np.ndarray | None = None
    inliers: int = 0
    points: int = 0
    confidence: float = 0.0
    frame_id: str = ""
    cloud: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    inlier_mask: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def to_json(self) -> dict[str, Any]:
        """The `houston estimate --json` object."""
        if not self.found:
            return {"found": False, "reason": self.reason, "points": self.points, "inliers": self.inliers}

        def vec(v: np.ndarray | None) -> list[float] | None:
            return None if v is None else [round(float(x), 6) for x in v]

        return {
            "found": True,
            "center": vec(self.center),
            "normal": vec(self.normal),
            "tip": vec(self.tip),
            "inliers": self.inliers,
            "points": self.points,
            "confidence": round(self.confidence, 4),
        }

    def transformed(self, T_a_frame: np.ndarray, frame_id: str) -> NeedleState:
        """The same state expressed in frame a, given T_a_frame (4, 4)."""
        R, p = T_a_frame[:3, :3], T_a_frame[:3, 3]

        def point(v: np.ndarray | None) -> np.ndarray | None:
            return None if v is None else R @ v + p

        return NeedleState(
            self.found,
            self.reason,
            point(self.center),
            None if self.normal is None else R @ self.normal,
            point(self.tip),
            self.inliers,
            self.points,
            self.confidence,
            frame_id,
            self.cloud @ R.T + p if len(self.cloud) else self.cloud,
            self.inlier_mask,
        )
