"""Statistics of the evaluation report: exact binomial intervals and per-method summaries."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError

__all__ = [
    "FAILURE_MODES",
    "FRACTION_EPS",
    "MAX_BISECTIONS",
    "MAX_FRACTION_TERMS",
    "QUANTILE_REL_TOL",
    "ChainSummary",
    "SuccessSummary",
    "beta_cdf",
    "beta_quantile",
    "clopper_pearson",
    "summarize_chains",
    "summarize_single",
]

FAILURE_MODES = ("P", "X", "Y")
# The incomplete beta's continued fraction (modified Lentz): stop when a step changes it by less
# than FRACTION_EPS (relative); it needs about sqrt(max(a, b)) terms, at most MAX_FRACTION_TERMS.
FRACTION_EPS = 1e-15
MAX_FRACTION_TERMS = 100_000
_FRACTION_TINY = 1e-300  # stands in for a zero denominator
# The beta quantile's bisection stops when its bracket is narrower than QUANTILE_REL_TOL of its
# upper end.
QUANTILE_REL_TOL = 1e-13
MAX_BISECTIONS = 2000


def _beta_fraction(x: float, a: float, b: float) -> float:
    """The continued fraction of the incomplete beta I_x(a, b) (Numerical Recipes' betacf),
    for 0 < x < (a + 1) / (a + b + 2), where it converges fast."""

    def nonzero(v: float) -> float:
        return v if abs(v) >= _FRACTION_TINY else _FRACTION_TINY

    c, d = 1.0, 1.0 / nonzero(1.0 - (a + b) * x / (a + 1.0))
    h = d
    for m in range(1, MAX_FRACTION_TERMS + 1):
        even = m * (b - m) * x / ((a + 2 * m - 1) * (a + 2 * m))
        d, c = 1.0 / nonzero(1.0 + even * d), nonzero(1.0 + even / c)
        h *= d * c
        odd = -(a + m) * (a + b + m) * x / ((a + 2 * m) * (a + 2 * m + 1))
        d, c = 1.0 / nonzero(1.0 + odd * d), nonzero(1.0 + odd / c)
        h *= d * c
        if abs(d * c - 1.0) < FRACTION_EPS:
            return h
    raise ConfigError(f"beta_cdf: no convergence in {MAX_FRACTION_TERMS} terms for a={a}, b={b}")


def beta_cdf(x: float, a: float, b: float) -> float:
    """The Beta(a, b) distribution's cumulative probability at x: the regularised incomplete beta
    function I_x(a, b), for shape parameters a, b > 0; 0 below x = 0, 1 above x = 1."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    if x < (a + 1.0) / (a + b + 2.0):
        return math.exp(log_front) * _beta_fraction(x, a, b) / a
    return 1.0 - math.exp(log_front) * _beta_fraction(1.0 - x, b, a) / b


def beta_quantile(p: float, a: float, b: float) -> float:
    """The x in [0, 1] where the Beta(a, b) distribution's cumulative probability is p (its
    inverse CDF, scipy's `beta.ppf`), for 0 < p < 1 and shape parameters a, b > 0; found by
    bisection to QUANTILE_REL_TOL of x."""
    if not (0.0 < p < 1.0 and a > 0.0 and b > 0.0):
        raise ConfigError(f"beta_quantile: need 0 < p < 1 and a, b > 0; got p={p}, a={a}, b={b}")
    low, high = 0.0, 1.0
    for _ in range(MAX_BISECTIONS):
        if high - low <= QUANTILE_REL_TOL * high:
            break
        mid = 0.5 * (low + high)
        if mid in (low, high):
            break
        if beta_cdf(mid, a, b) < p:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def clopper_pearson(successes: int, total: int, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) two-sided interval for a binomial proportion, as fractions."""
    if total < 1 or not 0 <= successes <= total:
        raise ConfigError(
            f"clopper_pearson: need 0 <= successes <= total, total >= 1; got {successes}/{total}"
        )
    alpha = 1.0 - confidence
    low = 0.0 if successes == 0 else beta_quantile(alpha / 2, successes, total - successes + 1)
    high = 1.0 if successes == total else beta_quantile(1 - alpha / 2, successes + 1, total - successes)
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
