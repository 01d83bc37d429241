"""The evaluation plan: the paper's trial counts, the --trials override, paired scenes across
methods, unique and stable keys."""

from collections import Counter

import pytest

from houston.control.methods import METHOD_NAMES
from houston.core.errors import ConfigError
from houston.server.eval.paper import MULTI_N_MAX, PAPER_SINGLE, PAPER_UNSEEN
from houston.server.eval.plan import TrialSpec, plan, protocol, scene_seed


def test_the_paper_protocol_is_the_default():
    trials = plan("single", METHOD_NAMES)
    per = Counter(t.method for t in trials)
    assert per == {
        "houston": 224,
        "houston_verified": 224,
        "houston_compensated": 224,
        "open_loop": 56,
        "open_loop_compensated": 56,
        "no_sim_data": 56,
        "shared_xy": 28,
        "depth_based": 28,
    }
    for m in ("houston", "houston_verified", "houston_compensated"):
        assert Counter(t.giver for t in trials if t.method == m) == {"PSM1": 112, "PSM2": 112}  # 108/112
    for m in ("open_loop", "open_loop_compensated", "no_sim_data"):
        assert Counter(t.giver for t in trials if t.method == m) == {"PSM1": 28, "PSM2": 28}
    for m in ("shared_xy", "depth_based"):  # one pass, left to right (the paper names no direction)
        assert Counter((t.giver, t.index) for t in trials if t.method == m) == {("PSM1", 0): 28}
    assert len({t.key for t in trials}) == len(trials)
    assert {t.repeat for t in trials} == {1}


def test_unseen_and_multi_follow_the_paper():
    unseen = plan("unseen", ("houston",))
    assert Counter(t.needle_id for t in unseen) == {2: 28, 3: 28, 4: 28}
    assert {t.giver for t in unseen} == {"PSM2"} and {t.method for t in unseen} == {"houston"}
    multi = plan("multi", ("houston", "open_loop"))
    assert Counter(t.config_id for t in multi) == {0: 5, 14: 5} and {t.method for t in multi} == {"houston"}
    assert {t.repeat for t in multi} == {MULTI_N_MAX} == {50} and {t.giver for t in multi} == {"PSM1"}
    both = plan("multi", ("houston", "open_loop", "houston_verified"))
    assert Counter(t.method for t in both) == {"houston": 10, "houston_verified": 10}
    assert len(plan("all", METHOD_NAMES)) == 3 * 224 + 2 * 56 + 56 + 28 + 28 + 2 * (3 * 28 + 10)


def test_every_method_has_the_papers_counts_in_one_table():
    assert set(PAPER_SINGLE) == set(METHOD_NAMES)
    assert {m: p.trials for m, p in PAPER_SINGLE.items()} == {
        "houston": 224,
        "houston_verified": 224,
        "open_loop": 56,
        "shared_xy": 28,
        "no_sim_data": 56,
        "depth_based": 28,
        "houston_compensated": 224,
        "open_loop_compensated": 56,
    }
    assert PAPER_UNSEEN.trials == 28
    assert protocol("a_new_method").trials == 56  # one pass both ways for a method the paper lacks


def test_trials_overrides_the_passes_of_every_method():
    trials = plan("single", METHOD_NAMES, passes=1)
    per = Counter(t.method for t in trials)
    assert per == {
        "houston": 56,
        "houston_verified": 56,
        "houston_compensated": 56,
        "open_loop": 56,
        "open_loop_compensated": 56,
        "no_sim_data": 56,
        "shared_xy": 28,
        "depth_based": 28,
    }
    two = plan("single", ("houston", "open_loop"), passes=2)
    assert len(two) == 2 * 2 * 2 * 28 and len({t.key for t in two}) == len(two)
    assert Counter(t.needle_id for t in plan("unseen", ("houston",), passes=2)) == {2: 56, 3: 56, 4: 56}
    assert len(plan("multi", ("houston",), passes=3)) == 10  # the chains are the paper's 5 + 5 always


def test_keys_are_stable_so_runs_resume_into_the_full_protocol():
    spec = TrialSpec("single", "houston", 3, "PSM1", 1, 1, 0, 0)
    assert spec.key == "single/houston/c03/PSM1/n1/p0"
    full = {t.key: t.seed for t in plan("all", METHOD_NAMES)}
    quick = plan("all", METHOD_NAMES, passes=1)
    assert all(full[t.key] == t.seed for t in quick)  # a quick run's trials count toward the full one
    # A run made before the paper's counts (one pass both ways for every method): the trials the
    # protocol still plans keep their keys and seeds, so they resume instead of running again.
    old = [
        TrialSpec("single", m, c, g, 1, 1, 0, scene_seed(0, c, g, 1, 0))
        for m in METHOD_NAMES
        for g in ("PSM1", "PSM2")
        for c in range(28)
    ]
    kept = [o for o in old if o.key in full]
    assert all(full[o.key] == o.seed for o in kept)
    assert len(kept) == 8 * 56 - 2 * 28  # Shared and Depth-Based now run left to right only


def test_every_method_meets_the_same_scenes_and_passes_come_in_order():
    trials = plan("single", METHOD_NAMES)
    scenes = {
        m: {(t.config_id, t.giver, t.index): t.seed for t in trials if t.method == m} for m in METHOD_NAMES
    }
    for m in METHOD_NAMES:
        assert all(scenes["houston"][k] == seed for k, seed in scenes[m].items())
    assert len(set(scenes["houston"].values())) == 224
    first = trials[: 6 * 56 + 28 + 28]  # pass 0 of every method comes before pass 1
    assert {t.index for t in first} == {0} and {t.method for t in first} == set(METHOD_NAMES)


def test_configs_limit_the_plan_and_bad_input_is_refused():
    assert {t.config_id for t in plan("single", ("open_loop",), configs=(3, 21))} == {3, 21}
    with pytest.raises(ConfigError, match="unknown suite"):
        plan("double", ("houston",))
    with pytest.raises(ConfigError, match="--configs"):
        plan("single", ("houston",), configs=(28,))
    with pytest.raises(ConfigError, match="--trials"):
        plan("single", ("houston",), passes=0)
