"""Errors of a needle estimate against ground truth (for benchmarks and tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.needle_state import NeedleState

__all__ = ["NeedleErrors", "needle_errors", "summarize"]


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
