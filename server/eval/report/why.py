"""`houston eval why`: for every failed trial of a run its chain of evidence and its cause
(`failure_cause`), then the causes counted per method and direction (giver -> receiver), then
why the chains ended (`chains`: the in-hand pose each handover started from)."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from houston.core.bench import other_arm
from houston.server.eval.failure_cause import TrialEvidence, cause_of, cause_table
from houston.server.eval.report.chains import chain_lines, handover_giver
from houston.server.recordings.results import REPORT_RESULTS

__all__ = ["failed_giver", "results_trials", "why_lines"]


def results_trials(run: Path) -> list[dict[str, Any]]:
    """The trial records of a run's results.json (a committed run keeps only that); none if
    there is none or it cannot be read."""
    path = run / REPORT_RESULTS
    try:
        trials = json.loads(path.read_text()).get("trials", [])
    except (OSError, ValueError, AttributeError):
        return []
    return [t for t in trials if isinstance(t, dict)]


def failed_giver(record: Mapping[str, Any]) -> str:
    """Who gave in a trial's failed handover: the first giver, or in a chain whoever held the
    needle after the handovers done (they alternate)."""
    return handover_giver(str(record["giver"]), int(record.get("handovers", 0)) + 1)


def why_lines(records: Iterable[Mapping[str, Any]], verbose: bool = True) -> list[str]:
    """The report's lines from a run's trial records: each failed trial (with `verbose`), then a
    cause table per method and suite (single, multi, unseen: a chain's last handover and an
    unseen needle fail differently from a single handover). Trials recorded before the evidence
    was (issue 31) are counted apart; then why the chains ended (`chains.chain_lines`)."""
    records = list(records)
    failed = [r for r in records if not r.get("success")]
    by_method: dict[str, list[tuple[str, str]]] = {}
    unexplained: dict[str, int] = {}
    out: list[str] = []
    for r in failed:
        method = str(r.get("method")) + (f" ({r['suite']})" if r.get("suite") else "")
        if r.get("evidence") is None:
            unexplained[method] = unexplained.get(method, 0) + 1
            continue
        evidence = TrialEvidence.from_json(r["evidence"])
        cause = cause_of(evidence)
        giver = failed_giver(r)
        direction = f"{giver} -> {other_arm(giver)}"
        by_method.setdefault(method, []).append((direction, cause))
        if verbose:
            out.append(f"{r['key']} ({r.get('failure_mode') or '-'}): {cause}")
            out += [f"    {line}" for line in evidence.lines()]
    for method, pairs in by_method.items():
        out += [
            "",
            f"{method}: {len(pairs)} failed trials by cause and direction",
            "",
            *cause_table(pairs).lines(),
        ]
    for method, n in unexplained.items():
        out.append(f"{method}: {n} failed trials recorded without evidence (run before issue 31's evidence)")
    if not failed:
        out.append("no failed trials")
    if any(r.get("suite") == "multi" for r in records):
        out += ["", "Why the chains ended", *chain_lines(records)]
    return out
