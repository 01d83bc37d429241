"""The project's targets beyond the paper (issues 15, 31 and 40), each with a run's figure for it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from houston.core.bench import ARM_NAMES
from houston.server.eval.paper import MULTI_CONFIGS, MULTI_N_MAX, MULTI_TRIALS, UNSEEN_NEEDLES
from houston.server.eval.report.aggregate import METHOD_LABELS
from houston.server.eval.report.hold_check import hold_check_agreement

__all__ = [
    "TARGET_CHAIN_AVG",
    "TARGET_DIRECTION",
    "TARGET_EVAL_MIN",
    "TARGET_FULL_CHAINS",
    "TARGET_HOLD_CHECK",
    "TARGET_PER_HANDOVER",
    "TARGET_SINGLE",
    "TARGET_UNSEEN",
    "Target",
    "targets",
    "targets_markdown",
]


@dataclass(frozen=True)
class Target:
    """A figure the project aims for: its label, the figure measured (None: this run has no
    trials for it), the bound, and whether it is met."""

    label: str
    measured: float | None
    bound: str
    met: bool | None


# The project's targets beyond the paper (issue 40's, which raised 15's and 31's): success rates
# as fractions, chain lengths in handovers, the wall time of `houston eval all` in minutes.
TARGET_SINGLE = {"houston": 0.96, "houston_verified": 0.99}
TARGET_DIRECTION = 0.95  # HOUSTON's single handovers in each direction (by giver)
TARGET_UNSEEN = {2: 0.90, 3: 0.90, 4: 0.85}
TARGET_CHAIN_AVG = {"towards": 30.0, "away": 26.0}  # HOUSTON's average handovers per start
TARGET_FULL_CHAINS = 8
TARGET_PER_HANDOVER = 0.98  # handovers done / handovers tried inside the chains, each method
TARGET_EVAL_MIN = 20.0
TARGET_HOLD_CHECK = 0.99


def _rate_target(label: str, trials: list[dict[str, Any]], bound: float) -> Target:
    """A success-rate target over `trials` (not run if there are none)."""
    rate = float(np.mean([r["success"] for r in trials])) if trials else None
    return Target(label, rate, f">= {100 * bound:.0f}%", None if rate is None else rate >= bound)


def targets(records: list[dict[str, Any]], run: dict[str, Any]) -> list[Target]:
    """Each target with the run's figure for it."""
    single = [r for r in records if r["suite"] == "single"]
    unseen = [r for r in records if r["suite"] == "unseen" and r["method"] == "houston"]
    out = (
        [
            _rate_target(f"{METHOD_LABELS.get(m, m)} single", [r for r in single if r["method"] == m], bound)
            for m, bound in TARGET_SINGLE.items()
        ]
        + [
            _rate_target(
                f"HOUSTON single, {giver} giving",
                [r for r in single if r["method"] == "houston" and r["giver"] == giver],
                TARGET_DIRECTION,
            )
            for giver in ARM_NAMES
        ]
        + [
            _rate_target(
                f"HOUSTON unseen needle {n}", [r for r in unseen if r["needle_id"] == n], TARGET_UNSEEN[n]
            )
            for n in UNSEEN_NEEDLES
        ]
    )
    multi = [r for r in records if r["suite"] == "multi"]
    for start, bound in TARGET_CHAIN_AVG.items():
        chains = [
            r["handovers"]
            for r in multi
            if r["method"] == "houston" and r["config_id"] == MULTI_CONFIGS[start]
        ]
        avg = float(np.mean(chains)) if chains else None
        out.append(
            Target(
                f"Table II, HOUSTON avg. handovers, {start.capitalize()}",
                avg,
                f">= {bound:.0f}",
                None if avg is None else avg >= bound,
            )
        )
    for method in TARGET_SINGLE:
        trials = [r for r in multi if r["method"] == method]
        tried = sum(r["handovers"] + (not r["success"]) for r in trials)
        rate = sum(r["handovers"] for r in trials) / tried if tried else None
        out.append(
            Target(
                f"Table II, {METHOD_LABELS.get(method, method)} per-handover success",
                rate,
                f">= {100 * TARGET_PER_HANDOVER:.0f}%",
                None if rate is None else rate >= TARGET_PER_HANDOVER,
            )
        )
    verified = [r["handovers"] for r in multi if r["method"] == "houston_verified"]
    full = sum(n >= MULTI_N_MAX for n in verified) if verified else None
    out.append(
        Target(
            f"Table II, HOUSTON verified chains of {MULTI_N_MAX}",
            None if full is None else float(full),
            f">= {TARGET_FULL_CHAINS} of {len(MULTI_CONFIGS) * MULTI_TRIALS}",
            None if full is None else full >= TARGET_FULL_CHAINS,
        )
    )
    hold = hold_check_agreement(records)
    dropped = hold.checked - hold.held
    for label, part, whole in (
        ("Hold check: held needles called held", hold.held - hold.false_alarms, hold.held),
        ("Hold check: dropped needles called dropped", dropped - hold.missed_drops, dropped),
    ):
        rate = part / whole if whole else None
        out.append(
            Target(
                label,
                rate,
                f">= {100 * TARGET_HOLD_CHECK:.0f}%",
                None if rate is None else rate >= TARGET_HOLD_CHECK,
            )
        )
    suites = {r["suite"] for r in records}
    elapsed = sum(s["elapsed_s"] for s in run.get("sessions", [])) / 60
    whole = suites == {"single", "multi", "unseen"} and elapsed > 0
    out.append(
        Target(
            "`houston eval all` wall (min)",
            elapsed if whole else None,
            f"<= {TARGET_EVAL_MIN:.0f}",
            elapsed <= TARGET_EVAL_MIN if whole else None,
        )
    )
    return out


def targets_markdown(found: list[Target]) -> list[str]:
    """The targets as a table: figure, bound, met / missed / not run."""
    rows = ["| Target | This run | Bound | |", "|---|---|---|---|"]
    for t in found:
        if t.measured is None:
            value = "not run"
        elif "%" in t.bound:
            value = f"{100 * t.measured:.1f}%"
        else:
            value = f"{t.measured:.1f}"
        verdict = "" if t.met is None else ("met" if t.met else "missed")
        rows.append(f"| {t.label} | {value} | {t.bound} | {verdict} |")
    return rows
