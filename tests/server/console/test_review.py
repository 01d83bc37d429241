"""Reviewing a recorded trial: list runs and trials (failures first), load, seek."""

import pytest

from houston.core.errors import ConfigError
from houston.server.console.review import ReviewSession
from houston.server.runs.evaluate import ResultStore, run_one
from houston.server.runs.plan import TrialSpec
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    out = root / "eval-1"
    world = SimWorld()
    store = ResultStore(out)
    for spec in (
        TrialSpec("single", "open_loop", 15, "PSM1", seed=15),
        TrialSpec("single", "open_loop", 12, "PSM1", seed=12),
    ):
        store.append(run_one(spec, world, out, "all"))
    world.close()
    return root


@pytest.mark.slow
def test_runs_and_trials_failures_first(runs):
    review = ReviewSession(runs)
    assert review.runs() == ["eval-1"]
    trials = review.trials("eval-1")
    assert len(trials) == 2 and [t["success"] for t in trials] == sorted(t["success"] for t in trials)


def test_load_and_seek(runs):
    review = ReviewSession(runs)
    with pytest.raises(ConfigError, match="load a recorded trial"):
        review.seek(0.0)
    key = review.trials("eval-1")[-1]["key"]
    recording = review.load("eval-1", key)
    t0, t1 = recording.span_s
    moment = review.seek(t1 + 100.0)
    assert moment.t_s == t1 and review.t_s == t1
    assert review.seek(t0 - 5.0).t_s == t0
    assert key in review.verdict_text()
    with pytest.raises(ConfigError, match="no recorded trial"):
        review.load("eval-1", "nope")
