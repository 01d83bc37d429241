"""Reviewing a recorded trial: list runs and trials (failures first) from any folder, load, seek."""

import shutil

import pytest

from houston.core.errors import ConfigError
from houston.server.console.review import ReviewSession
from houston.server.eval.evaluate import run_one
from houston.server.eval.plan import TrialSpec
from houston.server.recordings.results import ResultStore
from houston.sim.world import SimWorld

# Every test reads the module's two recorded trials (seconds to run).
pytestmark = pytest.mark.slow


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


def test_results_point_at_one_recording_file(runs):
    review = ReviewSession(runs)
    assert review.runs() == ["eval-1"]  # its recordings folder is no run of its own
    for trial in review.trials("eval-1"):
        assert (runs / "eval-1" / trial["recording"]).is_file()


def test_reopened_at_another_folder_it_lists_that_folders_runs(runs, tmp_path):
    review = ReviewSession(tmp_path)
    assert review.runs() == []
    assert review.open(str(runs)) == ["eval-1"]
    assert review.root == runs and review.runs() == ["eval-1"]
    labels = review.trial_choices("eval-1")
    assert len(labels) == 2
    for label, key in labels.items():
        assert label.startswith(key) and ("success" in label or "failure" in label)


def test_a_folder_of_bare_recordings_lists_them_with_their_verdicts(runs, tmp_path):
    bare = tmp_path / "copied"
    bare.mkdir()
    for f in (runs / "eval-1" / "recordings").glob("*.mcap"):
        shutil.copy(f, bare / f.name)
    (bare / ".half.mcap.partial").mkdir()  # a write in progress is no trial
    (bare / "junk.mcap").write_bytes(b"not a recording")
    expected = {t["key"]: t for t in ReviewSession(runs).trials("eval-1")}

    assert ReviewSession(tmp_path).runs() == ["copied"]
    review = ReviewSession(runs)
    assert review.open(bare) == ["."]
    trials = review.trials(".")
    assert {t["key"] for t in trials} == set(expected)
    assert [t["success"] for t in trials] == sorted(t["success"] for t in trials)
    for trial in trials:
        verdict = expected[trial["key"]]
        assert (trial["success"], trial["failure_mode"], trial["failure_phase"]) == (
            verdict["success"],
            verdict["failure_mode"],
            verdict["failure_phase"],
        )
    key = trials[0]["key"]
    label = next(label for label, k in review.trial_choices(".").items() if k == key)
    assert ("success" if trials[0]["success"] else f"failure {trials[0]['failure_mode']}") in label
    recording = review.load(".", key)
    assert recording.verdict()["key"] == key and key in review.verdict_text()


def test_a_folder_without_runs_is_refused_and_nothing_changes(runs, tmp_path):
    review = ReviewSession(runs)
    missing = tmp_path / "nowhere"
    with pytest.raises(ConfigError, match="nowhere"):
        review.open(missing)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ConfigError, match="empty"):
        review.open(empty)
    with pytest.raises(ConfigError, match="Folder"):
        review.open("  ")
    assert review.root == runs and review.runs() == ["eval-1"]
