"""The controller's hold check against the scorer: how often they agree, and how they disagree."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from houston.server.stats import clopper_pearson

__all__ = ["HOLD_CHECK_PHASES", "HoldCheckAgreement", "hold_check_agreement", "hold_check_markdown"]


@dataclass(frozen=True)
class HoldCheckAgreement:
    """The controller's own hold check against the scorer, over the single handovers whose
    check ran (the giver had opened): how many, how many agreed, and the two ways to disagree."""

    checked: int
    agreed: int
    false_alarms: int  # the needle was held; the check said it was not
    missed_drops: int  # the needle was not held; the check said it was
    held: int = 0  # the needle was held (the scorer's success)

    @property
    def rate(self) -> float:
        return self.agreed / self.checked if self.checked else float("nan")


HOLD_CHECK_PHASES = ("check", "done")  # a failed trial's phase when its check ran


def hold_check_agreement(records: list[dict[str, Any]]) -> HoldCheckAgreement:
    """`HoldCheckAgreement` over the single-handover trials (every method; trials recorded
    without the controller's verdict are left out)."""
    single = [r for r in records if r["suite"] == "single" and "perceived_success" in r]
    ran = [r for r in single if r["success"] or r.get("failure_phase") in HOLD_CHECK_PHASES]
    false_alarms = sum(r["success"] and not r["perceived_success"] for r in ran)
    missed = sum(not r["success"] and r["perceived_success"] for r in ran)
    held = sum(bool(r["success"]) for r in ran)
    return HoldCheckAgreement(len(ran), len(ran) - false_alarms - missed, false_alarms, missed, held)


def hold_check_markdown(agreement: HoldCheckAgreement) -> str:
    """One paragraph on the hold check's agreement with the scorer."""
    a = agreement
    if not a.checked:
        return "No single handover reached the hold check."
    low, high = clopper_pearson(a.agreed, a.checked)
    return (
        f"The controller's hold check (after the giver opens) agreed with the scorer in {a.agreed} of the"
        f" {a.checked} single handovers that reached it ({100 * a.rate:.1f}%, 95% CI {100 * low:.1f}–"
        f"{100 * high:.1f}): it called {a.false_alarms} held needles dropped and {a.missed_drops} dropped"
        f" needles held (held needles called held: {_ratio(a.held - a.false_alarms, a.held)}; dropped"
        f" needles called dropped: {_ratio(a.checked - a.held - a.missed_drops, a.checked - a.held)})."
        " A false alarm ends a chain that was fine; a missed drop lets it go on without the needle."
    )


def _ratio(part: int, whole: int) -> str:
    return f"{part} of {whole} ({100 * part / whole:.1f}%)" if whole else "none to check"
