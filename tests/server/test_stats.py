"""Evaluation statistics: exact intervals against published values and their invariants."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from houston.core.errors import ConfigError
from houston.server.stats import (
    beta_cdf,
    beta_quantile,
    clopper_pearson,
    summarize_chains,
    summarize_single,
)


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [
        # Rows of the paper's Table I (percent, one decimal).
        (28, 56, 36.3, 63.7),
        (2, 28, 0.9, 23.5),
        (53, 56, 85.1, 98.9),
        (6, 28, 8.3, 41.0),
        (108, 112, 91.1, 99.0),
        (26, 28, 76.5, 99.1),
        (21, 28, 55.1, 89.3),
    ],
)
def test_intervals_match_the_papers_table(k, n, low, high):
    lo, hi = clopper_pearson(k, n)
    assert (round(100 * lo, 1), round(100 * hi, 1)) == (low, high)


def test_the_ends_are_exact():
    # All failures: the upper end is 1 - (alpha/2)^(1/n); all successes mirror it.
    lo, hi = clopper_pearson(0, 10)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10))
    lo, hi = clopper_pearson(10, 10)
    assert hi == 1.0 and lo == pytest.approx(0.025 ** (1 / 10))


@pytest.mark.parametrize(
    ("k", "n", "low", "high"),
    [(0, 10, 0.0, 0.3085), (10, 10, 0.6915, 1.0), (5, 10, 0.1871, 0.8129), (1, 20, 0.0013, 0.2487)],
)
def test_intervals_match_textbook_values(k, n, low, high):
    lo, hi = clopper_pearson(k, n)
    assert (round(lo, 4), round(hi, 4)) == (low, high)


@pytest.mark.slow
def test_intervals_match_scipy():
    stats = pytest.importorskip("scipy.stats")
    for k, n in [(1, 3), (7, 40), (28, 56), (131, 136), (1, 5000), (4999, 5000), (2500, 5000)]:
        for confidence in (0.9, 0.95, 0.99):
            alpha = 1 - confidence
            want = (
                stats.beta.ppf(alpha / 2, k, n - k + 1),
                stats.beta.ppf(1 - alpha / 2, k + 1, n - k),
            )
            np.testing.assert_allclose(clopper_pearson(k, n, confidence), want, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("x", [1e-6, 0.1, 0.37, 0.5, 0.9, 1 - 1e-6])
def test_beta_cdf_matches_closed_forms(x):
    # I_x(a, 1) = x^a and I_x(1, b) = 1 - (1 - x)^b; Beta(a, a) is symmetric about 1/2.
    assert beta_cdf(x, 3.0, 1.0) == pytest.approx(x**3, rel=1e-12)
    assert beta_cdf(x, 1.0, 4.0) == pytest.approx(1 - (1 - x) ** 4, rel=1e-12)
    assert beta_cdf(x, 2.5, 7.0) + beta_cdf(1 - x, 7.0, 2.5) == pytest.approx(1.0, abs=1e-14)
    assert beta_cdf(0.5, 40.0, 40.0) == pytest.approx(0.5, abs=1e-14)
    assert (beta_cdf(0.0, 2.0, 3.0), beta_cdf(1.0, 2.0, 3.0)) == (0.0, 1.0)


@given(st.floats(0.001, 0.999), st.integers(1, 2000), st.integers(1, 2000))
def test_beta_quantile_inverts_the_cdf(p, a, b):
    x = beta_quantile(p, a, b)
    assert 0.0 < x < 1.0
    assert beta_cdf(x, a, b) == pytest.approx(p, abs=1e-9)


def test_beta_quantile_refuses_probabilities_outside_0_1():
    with pytest.raises(ConfigError, match="beta_quantile"):
        beta_quantile(1.0, 2.0, 3.0)
    with pytest.raises(ConfigError, match="beta_quantile"):
        beta_quantile(0.5, 0.0, 3.0)


@given(st.integers(1, 300).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_the_interval_contains_the_estimate(kn):
    k, n = kn
    lo, hi = clopper_pearson(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_bad_counts_are_refused():
    with pytest.raises(ConfigError, match="clopper_pearson"):
        clopper_pearson(5, 3)


def test_summary_counts_failure_modes_and_times_successes_only():
    rows = [
        {"success": True, "failure_mode": None, "sim_s_per_handover": 10.0},
        {"success": True, "failure_mode": None, "sim_s_per_handover": 14.0},
        {"success": False, "failure_mode": "Y", "sim_s_per_handover": 99.0},
        {"success": False, "failure_mode": "P", "sim_s_per_handover": 99.0},
    ]
    s = summarize_single("m", rows)
    assert (s.successes, s.total, s.rate) == (2, 4, 0.5)
    assert s.failures == {"P": 1, "X": 0, "Y": 1}
    assert s.time_mean_s == 12.0 and s.time_std_s == pytest.approx(2.8284, abs=1e-3)


def test_summary_averages_wall_seconds_of_the_same_trials():
    rows = [
        {"success": True, "failure_mode": None, "sim_s_per_handover": 10.0, "wall_s": 4.0},
        {"success": True, "failure_mode": None, "sim_s_per_handover": 14.0, "wall_s": 6.0},
        {"success": False, "failure_mode": "Y", "sim_s_per_handover": 99.0, "wall_s": 50.0},
    ]
    assert summarize_single("m", rows).wall_mean_s == 5.0
    assert np.isnan(summarize_single("m", [{"success": True, "sim_s_per_handover": 1.0}]).wall_mean_s)


def test_chains_count_each_handover_as_a_trial():
    # The paper's Away chains: 12, 45, 23, 35, 16 handovers, each ended by a failure.
    away = summarize_chains([12, 45, 23, 35, 16], [True] * 5)
    assert (away.handovers, away.attempts) == (131, 136) and away.rate == pytest.approx(131 / 136)
    assert (away.low, away.high) == clopper_pearson(131, 136)
    # A chain stopped at N_max adds successes only.
    towards = summarize_chains([50, 50, 50, 20, 23], [False, False, False, True, True])
    assert towards.attempts == 195
    empty = summarize_chains([], [])
    assert empty.attempts == 0 and np.isnan(empty.rate) and np.isnan(empty.low)
