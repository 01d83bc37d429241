"""Statistics of the evaluation report: exact binomial intervals and per-method summaries."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from scipy.stats import beta

from houston.core.errors import ConfigError

FAILURE_MODES = ("P", "X", "Y")


def clopper_pearson(successes: int, total: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided interval for a binomial proportion, as fractions."""
    if total < 1 or not 0 <= successes <= total:
        raise ConfigError(
            f"clopper_pearson: need 0 <= successes <= total, total >= 1; got {successes}/{total}"
        )
    alpha = 1.0 - confidence
    low = 0.0 if successes == 0 else float(beta.ppf(alpha / 2, successes, total - successes + 1))
    high = 1.0 if successes == total else float(beta.ppf(1 - alpha / 2, successes + 1, total - successes))
    return low, high


@dataclass(frozen=True)
class SuccessSummary:
    """One row of Table I: successes/total, interval, completion time (simulated s), failures,
    and the wall seconds the same (successful) trials took."""

    label: str
    successes: int
    total: int
    low: float
    high: float
    time_mean_s: float
    time_std_s: float
    failures: dict[str, int]
    wall_mean_s: float = float("nan")

    @property
    def rate(self) -> float:
        return self.successes / self.total


def summarize_single(label: str, records: Iterable[dict]) -> SuccessSummary:
    """Table I row from trial records (`success`, `failure_mode`, `sim_s_per_handover`, and
    `wall_s` where recorded); the completion time (and wall time) averages the successful
    trials, as in the paper."""
    rows = list(records)
    if not rows:
        raise ConfigError(f"no trials for {label}")
    successes = sum(bool(r["success"]) for r in rows)
    low, high = clopper_pearson(successes, len(rows))
    times = np.array([r["sim_s_per_handover"] for r in rows if r["success"]], float)
    failures = {m: sum(r.get("failure_mode") == m for r in rows) for m in FAILURE_MODES}
    walls = np.array([r["wall_s"] for r in rows if r["success"] and "wall_s" in r], float)
    return SuccessSummary(
        label,
        successes,
        len(rows),
        low,
        high,
        float(times.mean()) if len(times) else float("nan"),
        float(times.std(ddof=1)) if len(times) > 1 else float("nan"),
        failures,
        float(walls.mean()) if len(walls) else float("nan"),
    )


@dataclass(frozen=True)
class ChainSummary:
    """Multiple handovers in one start configuration: handovers done, the chains that ended in
    a failure, and the per-handover success rate with its exact interval (each handover a
    Bernoulli trial; a chain stopped at N_max adds successes only)."""

    handovers: int
    failures: int
    low: float
    high: float

    @property
    def attempts(self) -> int:
        return self.handovers + self.failures

    @property
    def rate(self) -> float:
        return self.handovers / self.attempts if self.attempts else float("nan")


def summarize_chains(handovers: Iterable[int], failed: Iterable[bool]) -> ChainSummary:
    """Per-handover success of a set of chains: handovers done per chain, whether it failed."""
    done, fails = sum(int(h) for h in handovers), sum(bool(f) for f in failed)
    low, high = clopper_pearson(done, done + fails) if done + fails else (float("nan"), float("nan"))
    return ChainSummary(done, fails, low, high)
