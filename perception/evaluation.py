"""Errors of a needle estimate against ground truth (for benchmarks and tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.needle_state import NeedleState

__all__ = [
    "CONFIDENCE_THRESHOLDS",
    "RELIABLE_MM",
    "NeedleErrors",
    "ReliabilityRow",
    "needle_errors",
    "reliability",
    "summarize",
]

# How close (mm) an answer's centre must be to the truth to count as right in the reliability
# table, and the confidence thresholds the table is read at.
RELIABLE_MM = 2.0
CONFIDENCE_THRESHOLDS = (0.0, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


@dataclass(frozen=True)
class NeedleErrors:
    """Centre error (mm), normal error (deg, sign-free), tip error (mm; NaN without a tip)."""

    center_mm: float
    normal_deg: float
    tip_mm: float


def needle_errors(state: NeedleState, T_frame_needle: np.ndarray, radius_m: float) -> NeedleErrors:
    """Errors of a found state against the true needle pose (4, 4) in the state's frame; the true
    tip is arc angle 0, (r, 0, 0) in the needle frame."""
    assert state.found and state.center is not None and state.normal is not None
    center = np.linalg.norm(state.center - T_frame_needle[:3, 3]) * 1e3
    cos = abs(float(state.normal @ T_frame_needle[:3, 2]))
    normal = float(np.rad2deg(np.arccos(min(1.0, cos))))
    tip_true = T_frame_needle[:3, :3] @ np.array([radius_m, 0.0, 0.0]) + T_frame_needle[:3, 3]
    tip = float("nan") if state.tip is None else float(np.linalg.norm(state.tip - tip_true) * 1e3)
    return NeedleErrors(float(center), normal, tip)


def summarize(errors: list[NeedleErrors], attempts: int, correct_mm: float = 5.0) -> dict[str, float]:
    """Detection rate, rate of detections whose centre is within `correct_mm`, and the median
    and p90 of each error."""
    out = {
        "detection_rate": len(errors) / max(attempts, 1),
        "correct_rate": sum(e.center_mm < correct_mm for e in errors) / max(attempts, 1),
    }
    for name in ("center_mm", "normal_deg", "tip_mm"):
        values = np.array([getattr(e, name) for e in errors], dtype=float)
        values = values[np.isfinite(values)]
        out[f"{name}_median"] = float(np.median(values)) if len(values) else float("nan")
        out[f"{name}_p90"] = float(np.percentile(values, 90)) if len(values) else float("nan")
    return out


@dataclass(frozen=True)
class ReliabilityRow:
    """Of the answers (found states) given confidence >= `threshold`: how many, the share whose
    centre lies within RELIABLE_MM of the truth (NaN with none), and how many were answers on a
    scene that holds no needle (false positives)."""

    threshold: float
    answers: int
    right_share: float
    false_positives: int


def reliability(
    answers: list[tuple[float, bool, bool]], thresholds: tuple[float, ...] = CONFIDENCE_THRESHOLDS
) -> list[ReliabilityRow]:
    """The reliability table of `answers`, each (confidence, right: centre within RELIABLE_MM,
    ghost: on a scene without a needle); a ghost is never right."""
    rows = []
    for c in thresholds:
        kept = [(right and not ghost, ghost) for conf, right, ghost in answers if conf >= c]
        right = sum(r for r, _ in kept)
        rows.append(
            ReliabilityRow(c, len(kept), right / len(kept) if kept else float("nan"), sum(g for _, g in kept))
        )
    return rows
