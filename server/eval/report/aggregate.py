"""Aggregation of a run's trial records into the lines of Tables I and II, and of two runs into
one comparison, line by line."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from houston.control.methods import METHODS
from houston.core.bench import ARM_NAMES
from houston.server.eval.paper import (
    MULTI_CONFIGS,
    PAPER_TABLE_ONE,
    PAPER_TABLE_TWO,
    LineKey,
    PaperChains,
    PaperLine,
)
from houston.server.stats import ChainSummary, SuccessSummary, summarize_chains, summarize_single

__all__ = [
    "DIRECTION",
    "METHOD_LABELS",
    "Line",
    "chain_row",
    "chain_summary",
    "comparison",
    "line_label",
    "table_one",
    "table_one_lines",
    "table_two",
    "within",
]

METHOD_LABELS = {name: m.label for name, m in METHODS.items()}
DIRECTION = {ARM_NAMES[0]: "Left to Right", ARM_NAMES[1]: "Right to Left"}


@dataclass(frozen=True)
class Line:
    """A line of our Table I: its key, label, our summary and the paper's line (if any)."""

    key: LineKey
    label: str
    ours: SuccessSummary
    paper: PaperLine | None

    @property
    def paper_within(self) -> bool | None:
        """Whether the paper's rate lies inside our 95% interval (None: no paper line)."""
        return None if self.paper is None else within(self.paper.rate, self.ours)


def within(rate: float, s: SuccessSummary | ChainSummary) -> bool:
    """The marking rule: `rate` lies inside the interval [low, high] of `s`."""
    return bool(s.low <= rate <= s.high)


def line_label(key: LineKey) -> str:
    """The label of a Table I line: the method's, with its direction and needle where given."""
    method, giver, needle = key
    label = METHOD_LABELS.get(method, method)
    if needle != 1:
        return f"{label} ({DIRECTION.get(giver or '', 'both directions')}, Needle {needle})"
    return label if giver is None else f"{label} ({DIRECTION.get(giver, giver)})"


def _line_groups(records: list[dict[str, Any]]) -> list[tuple[LineKey, list[dict[str, Any]]]]:
    single = [r for r in records if r["suite"] == "single"]
    groups: list[tuple[LineKey, list[dict[str, Any]]]] = []
    for method in [*METHOD_LABELS, *sorted({r["method"] for r in single} - set(METHOD_LABELS))]:
        mine = [r for r in single if r["method"] == method]
        if mine:
            groups.append(((method, None, 1), mine))
        if method == "houston":
            for giver in DIRECTION:
                part = [r for r in mine if r["giver"] == giver]
                if part:
                    groups.append(((method, giver, 1), part))
    unseen = [r for r in records if r["suite"] == "unseen"]
    for needle, giver, method in sorted({(r["needle_id"], r["giver"], r["method"]) for r in unseen}):
        part = [r for r in unseen if (r["needle_id"], r["giver"], r["method"]) == (needle, giver, method)]
        groups.append(((method, giver, needle), part))
    return groups


def table_one_lines(records: list[dict[str, Any]]) -> list[Line]:
    """Lines of Table I, each with the paper's line where it has one."""
    return [
        Line(key, line_label(key), summarize_single(line_label(key), part), PAPER_TABLE_ONE.get(key))
        for key, part in _line_groups(records)
    ]


def table_one(records: list[dict[str, Any]]) -> list[SuccessSummary]:
    """Rows of Table I: each method over both directions, HOUSTON per direction, unseen needles."""
    return [line.ours for line in table_one_lines(records)]


def table_two(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Multiple-handover trials per method and start configuration, keyed `METHOD/START` (START:
    towards / away), in pass order; HOUSTON's first, then the others that ran chains."""
    multi = [r for r in records if r["suite"] == "multi"]
    methods = sorted({r["method"] for r in multi}, key=lambda m: (m != "houston", m))
    return {
        f"{m}/{name}": sorted(
            (r for r in multi if r["method"] == m and r["config_id"] == cid), key=lambda r: r["index"]
        )
        for m in methods or ["houston"]
        for name, cid in MULTI_CONFIGS.items()
    }


def chain_row(key: str) -> tuple[str, str, PaperChains | None]:
    """A Table II key's start configuration, its label and the paper's line (the paper ran
    HOUSTON's chains only)."""
    method, start = key.split("/", 1)
    label = f"{start.capitalize()} config." + (
        "" if method == "houston" else f" ({METHOD_LABELS.get(method, method)})"
    )
    return start, label, PAPER_TABLE_TWO.get(start) if method == "houston" else None


def chain_summary(trials: list[dict[str, Any]]) -> ChainSummary:
    """Per-handover success of multiple-handover trials."""
    return summarize_chains([r["handovers"] for r in trials], [not r["success"] for r in trials])


def comparison(records: list[dict[str, Any]], other: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Table I line by line for this run and a second one: successes, totals, rates and the
    differences (second minus this), and whether the second's rate lies inside this run's
    95% interval."""
    mine = {line.key: line.ours for line in table_one_lines(records)}
    theirs = {line.key: line.ours for line in table_one_lines(other)}
    rows = []
    for key in [*mine, *(k for k in theirs if k not in mine)]:
        a, b = mine.get(key), theirs.get(key)
        row: dict[str, Any] = {"key": list(key), "label": line_label(key)}
        for name, s in (("this", a), ("second", b)):
            row[name] = None if s is None else {"successes": s.successes, "total": s.total, "rate": s.rate}
        if a is not None and b is not None:
            row["delta_pp"] = 100 * (b.rate - a.rate)
            row["delta_successes"] = b.successes - a.successes if a.total == b.total else None
            row["second_within"] = within(b.rate, a)
        rows.append(row)
    return rows
