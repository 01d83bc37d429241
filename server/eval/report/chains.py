"""Why a chain ends: for every handover of a run's chains, the in-hand pose it started from
(`houston.server.eval.in_hand`: where the last grasp left the needle) beside what became of it,
against the poses single handovers start from.

A chain's first handover starts from a start configuration; handover k > 1 from the pose the
(k-1)th grasp left (`in_hand[k - 2]` of the trial record). The presentation before handover k
turns the holding wrist but cannot change that pose, so if chains end because grasps leave the
needle at a difficult angle (the paper's reading), the handovers that failed started from poses
further from the start configurations than those that succeeded; if they end for the receiving
arm's own error (ours), the two look alike.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from houston.core.bench import other_arm

__all__ = ["ChainStart", "chain_lines", "chain_starts", "handover_giver"]

SUCCEEDED, FAILED = "succeeded", "failed (ended the chain)"
# The in-hand measures the table shows, with their headings.
MEASURES = (
    ("off_start_deg", "off the nearest start orientation (deg)"),
    ("tilt_deg", "wire's tilt in the jaws (deg)"),
    ("off_start_arc_mm", "|arc offset| from that start's grip (mm)"),
    ("depth_mm", "depth in the jaws (mm)"),
)


@dataclass(frozen=True)
class ChainStart:
    """One handover of a chain: its method, trial key, giver and index in the chain (1-based),
    the in-hand pose it started from (None: a start configuration) and whether it succeeded;
    `cause`, for the handover that ended the chain, the failure's cause."""

    method: str
    key: str
    giver: str
    index: int
    start: Mapping[str, float] | None
    success: bool
    cause: str | None = None


def handover_giver(first_giver: str, index: int) -> str:
    """Who gives the `index`th handover (1-based) of a trial `first_giver` began: the arms take
    turns."""
    return first_giver if index % 2 else other_arm(first_giver)


def chain_starts(records: Iterable[Mapping[str, Any]]) -> list[ChainStart]:
    """Every handover tried in the run's chains (suite `multi`) that records its in-hand poses."""
    out: list[ChainStart] = []
    for r in records:
        if r.get("suite") != "multi" or "in_hand" not in r:
            continue
        done, held = int(r["handovers"]), list(r["in_hand"])
        tried = done if r.get("success") else done + 1
        for k in range(1, tried + 1):
            start = None if k == 1 else held[k - 2]
            failed = k == done + 1
            giver = handover_giver(str(r["giver"]), k)
            cause = r.get("cause") if failed else None
            out.append(ChainStart(str(r["method"]), str(r["key"]), giver, k, start, not failed, cause))
    return out


def _value(start: ChainStart, name: str) -> float:
    if start.start is None:  # a start configuration: on it exactly, at the grip depth
        return float("nan") if name == "depth_mm" else 0.0
    value = float(start.start[name])
    return abs(value) if name == "off_start_arc_mm" else value


def _cell(values: list[float]) -> str:
    v = np.array([x for x in values if np.isfinite(x)])
    if not len(v):
        return "-"
    return f"{np.median(v):.1f} / {np.percentile(v, 90):.1f}"


def chain_lines(records: Iterable[Mapping[str, Any]]) -> list[str]:
    """The chain table per method (markdown), then each chain end's start pose and cause."""
    starts = chain_starts(records)
    if not starts:
        return ["no chains with in-hand poses in this run (recorded before issue 40's measure)"]
    out: list[str] = []
    for method in dict.fromkeys(s.method for s in starts):
        mine = [s for s in starts if s.method == method]
        out += [
            "",
            f"{method}: the handovers of its chains by the in-hand pose they started from"
            " (median / 90th percentile; handover 1 starts from a start configuration)",
            "",
            "| handover | n | " + " | ".join(title for _, title in MEASURES) + " |",
            "|---|---|" + "---|" * len(MEASURES),
        ]
        for label, group in (
            ("1, " + SUCCEEDED, [s for s in mine if s.index == 1 and s.success]),
            ("1, " + FAILED, [s for s in mine if s.index == 1 and not s.success]),
            ("2+, " + SUCCEEDED, [s for s in mine if s.index > 1 and s.success]),
            ("2+, " + FAILED, [s for s in mine if s.index > 1 and not s.success]),
        ):
            if group:
                cells = [_cell([_value(s, name) for s in group]) for name, _ in MEASURES]
                out.append(f"| {label} | {len(group)} | " + " | ".join(cells) + " |")
        ends = [s for s in mine if not s.success]
        if ends:
            out += ["", f"{method}: where each chain ended"]
            for s in ends:
                pose = (
                    "a start configuration"
                    if s.start is None
                    else ", ".join(f"{name} {_value(s, name):.1f}" for name, _ in MEASURES)
                )
                cause = s.cause or "no cause recorded"
                out.append(f"- `{s.key}` handover {s.index}, {s.giver} giving ({cause}): started from {pose}")
    return out
