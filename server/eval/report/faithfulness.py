"""The check of the simulator's faithfulness: its baselines against the robot's (docs/calibration.md)."""

from __future__ import annotations

from typing import Any

from houston.server.eval.paper import PAPER_OPEN_LOOP

__all__ = [
    "FAITHFUL_DEPTH_P_SHARE",
    "FAITHFUL_OPEN_LOOP_MAX",
    "FAITHFUL_OPEN_LOOP_MIN",
    "FAITHFUL_OPEN_LOOP_Y_SHARE",
    "faithfulness",
]

# Bounds of the check, fractions of a method's trials (Open Loop's rate) or of its failures.
FAITHFUL_OPEN_LOOP_MIN = 0.35
FAITHFUL_OPEN_LOOP_MAX = 0.65
FAITHFUL_OPEN_LOOP_Y_SHARE = 2 / 3
FAITHFUL_DEPTH_P_SHARE = 0.5


def _share(part: int, whole: int) -> str:
    return f"{100 * part / whole:.0f}%" if whole else "-"


def faithfulness(records: list[dict[str, Any]]) -> str:
    """The sim check, against the robot's baselines (docs/calibration.md): Open Loop should
    succeed about as often as on the real dVRK (50%, `PAPER_OPEN_LOOP`; faithful within
    `FAITHFUL_OPEN_LOOP_MIN`..`FAITHFUL_OPEN_LOOP_MAX`) and miss along y as it did there (at
    least `FAITHFUL_OPEN_LOOP_Y_SHARE` of its failures Y), and Depth-Based should fail mostly in
    presentation (more than `FAITHFUL_DEPTH_P_SHARE` of its failures P). Each check says met or
    missed, and what a miss asks of the simulator."""
    single = [r for r in records if r["suite"] == "single"]
    ol = [r for r in single if r["method"] == "open_loop"]
    if not ol:
        return "No Open Loop trials in this run, so the simulator's cable-error model was not checked."
    rate = sum(r["success"] for r in ol) / len(ol)
    if rate > FAITHFUL_OPEN_LOOP_MAX:
        verdict = (
            f"too weak: Open Loop succeeds far more often than the paper's {100 * PAPER_OPEN_LOOP:.0f}%; "
            "the simulator's positioning error must be raised (fix the simulator, never the numbers)"
        )
    elif rate < FAITHFUL_OPEN_LOOP_MIN:
        verdict = (
            f"too strong: Open Loop fails far more often than the paper's {100 * PAPER_OPEN_LOOP:.0f}%; "
            "the simulator's positioning error must be lowered"
        )
    else:
        verdict = f"plausible: within reach of the paper's {100 * PAPER_OPEN_LOOP:.0f}% on the real dVRK"
    lines = [f"Open Loop succeeded in {100 * rate:.1f}% of {len(ol)} trials; the cable-error model is"]
    lines[0] += f" {verdict}."
    failed = [r for r in ol if not r["success"]]
    y = sum(r.get("failure_mode") == "Y" for r in failed)
    met = bool(failed) and y / len(failed) >= FAITHFUL_OPEN_LOOP_Y_SHARE
    lines.append(
        f"Of its {len(failed)} failures {y} were Y ({_share(y, len(failed))}; on the robot all 28 were Y,"
        f" and at least {100 * FAITHFUL_OPEN_LOOP_Y_SHARE:.0f}% is asked): "
        + ("met." if met else "missed: the simulated arm does not err along the robot's axis.")
    )
    depth = [r for r in single if r["method"] == "depth_based"]
    if depth:
        failed = [r for r in depth if not r["success"]]
        p = sum(r.get("failure_mode") == "P" for r in failed)
        met = bool(failed) and p / len(failed) > FAITHFUL_DEPTH_P_SHARE
        lines.append(
            f"Depth-Based Presentation failed {len(failed)} of {len(depth)} trials, {p} in presentation"
            f" ({_share(p, len(failed))}; the paper's 22 failures were all P): "
            + ("met." if met else "missed: its failures are not mostly presentation failures.")
        )
    return " ".join(lines)
