"""The evaluation plan: the paper's trial counts, paired scenes across methods, unique keys."""

import pytest

from houston.core.errors import ConfigError
from houston.server.runs.plan import MULTI_N_MAX, plan


def test_single_is_every_configuration_both_ways_per_method_and_pass():
    trials = plan("single", ("houston", "open_loop"), passes=2)
    assert len(trials) == 2 * 2 * 2 * 28
    assert len({t.key for t in trials}) == len(trials)
    assert {t.giver for t in trials} == {"PSM1", "PSM2"} and {t.repeat for t in trials} == {1}


def test_every_method_meets_the_same_scenes():
    trials = plan("single", ("houston", "open_loop"))
    seeds = {
        m: [(t.config_id, t.giver, t.seed) for t in trials if t.method == m] for m in ("houston", "open_loop")
    }
    assert seeds["houston"] == seeds["open_loop"]
    assert len({s for _, _, s in seeds["houston"]}) == 56


def test_multi_and_unseen_run_the_first_method():
    multi = plan("multi", ("houston", "open_loop"))
    assert len(multi) == 10 and {t.method for t in multi} == {"houston"}
    assert {t.config_id for t in multi} == {0, 14} and {t.repeat for t in multi} == {MULTI_N_MAX}
    assert {t.giver for t in multi} == {"PSM1"}
    unseen = plan("unseen", ("houston",))
    assert (
        len(unseen) == 3 * 28
        and {t.needle_id for t in unseen} == {2, 3, 4}
        and {t.giver for t in unseen} == {"PSM2"}
    )
    assert len(plan("all", ("houston",))) == 56 + 10 + 84


def test_configs_limit_the_plan_and_bad_input_is_refused():
    assert {t.config_id for t in plan("single", ("open_loop",), configs=(3, 21))} == {3, 21}
    with pytest.raises(ConfigError, match="unknown suite"):
        plan("double", ("houston",))
    with pytest.raises(ConfigError, match="--configs"):
        plan("single", ("houston",), configs=(28,))
    with pytest.raises(ConfigError, match="--trials"):
        plan("single", ("houston",), passes=0)
