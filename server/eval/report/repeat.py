"""`houston eval same`: whether two runs of the same trials (one recorded, one not; or the same
command twice) ran them identically, trial by trial.

Two trials are the same trial when their keys and seeds agree; they ran identically when what
the scorer recorded agrees exactly: the outcome, the handovers done, the failure's mode, phase
and cause, the simulated time per handover and per phase, the corrections still needed and the
in-hand poses. Wall time and the recording's own name are left out (they are not the trial),
and so is a field only one of the two records has (a run made before that field was recorded).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["NOT_THE_TRIAL", "SameTrials", "same_trials"]

NOT_THE_TRIAL = ("wall_s", "recording")
"""Fields of a trial record that say how it was run, not what happened."""


@dataclass(frozen=True)
class SameTrials:
    """Per method: trials in both runs, those identical, and the keys of those that are not."""

    common: dict[str, int]
    identical: dict[str, int]
    differing: dict[str, list[str]]

    @property
    def all_identical(self) -> bool:
        return all(self.identical[m] == n for m, n in self.common.items())

    def lines(self) -> list[str]:
        out = ["| method | trials in both runs | identical |", "|---|---|---|"]
        out += [f"| {m} | {n} | {self.identical[m]} |" for m, n in self.common.items()]
        for method, keys in self.differing.items():
            out += [f"{method}: differ: " + ", ".join(f"`{k}`" for k in keys[:20])]
        return out


def _same(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    shared = (set(a) & set(b)) - set(NOT_THE_TRIAL)
    return all(a[k] == b[k] for k in shared)


def same_trials(a: Iterable[Mapping[str, Any]], b: Iterable[Mapping[str, Any]]) -> SameTrials:
    """Compare the trials two runs have in common (same key and seed)."""
    theirs = {(r["key"], r["seed"]): r for r in b}
    common: dict[str, int] = {}
    identical: dict[str, int] = {}
    differing: dict[str, list[str]] = {}
    for r in a:
        other = theirs.get((r["key"], r["seed"]))
        if other is None:
            continue
        method = f"{r['method']} ({r['suite']})"
        common[method] = common.get(method, 0) + 1
        identical.setdefault(method, 0)
        if _same(r, other):
            identical[method] += 1
        else:
            differing.setdefault(method, []).append(str(r["key"]))
    return SameTrials(common, identical, differing)
