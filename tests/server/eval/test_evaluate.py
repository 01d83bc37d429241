"""`houston eval`: durable results, resumption after kill -9 without loss or double counting."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from houston.core.errors import ConfigError
from houston.server.cli import main
from houston.server.eval.evaluate import EvalConfig, RunFile
from houston.server.recordings.results import RESULTS, ResultStore

ARGS = ["single", "--methods", "open_loop", "--configs", "3", "21", "--workers", "1", "--record", "none"]


def _lines(path):
    return path.read_text().splitlines() if path.exists() else []


@pytest.mark.slow
def test_a_killed_run_resumes_without_losing_or_repeating_trials(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "houston.server.cli", "eval", *ARGS, "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while len(_lines(out / RESULTS)) < 1 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = _lines(out / RESULTS)
    assert 1 <= len(before) < 4, "the kill should land mid-run"

    assert main(["eval", *ARGS, "--out", str(out)]) == 0
    after = _lines(out / RESULTS)
    assert after[: len(before)] == before
    keys = [json.loads(line)["key"] for line in after]
    assert len(keys) == len(set(keys)) == 4
    report = (out / "report.md").read_text()
    assert "| Open Loop | " in report and "/4 |" in report
    run = json.loads((out / "run.json").read_text())
    assert len(run["sessions"]) == 2 and sum(s["trials_run"] for s in run["sessions"]) == 4


def test_a_torn_last_line_is_dropped_and_duplicates_count_once(tmp_path):
    from houston.server.recordings.results import RECORD_FIELDS

    def record(success: bool) -> dict:
        return dict.fromkeys(RECORD_FIELDS, 0) | {"key": "a", "success": success}

    store = ResultStore(tmp_path)
    store.append(record(True))
    store.append(record(False))
    with open(tmp_path / RESULTS, "a") as f:
        f.write('{"key": "b", "succ')
    again = ResultStore(tmp_path)
    assert again.records() == [record(True)]


def test_another_seed_into_the_same_directory_is_refused(tmp_path):
    RunFile(tmp_path, EvalConfig(seed=0))
    with pytest.raises(ConfigError, match="same seed"):
        RunFile(tmp_path, EvalConfig(seed=1))


def test_a_session_killed_before_counting_its_last_trial_is_brought_up_to_the_results(tmp_path):
    RunFile(tmp_path, EvalConfig())  # killed after writing one result line, before counting it
    again = RunFile(tmp_path, EvalConfig())
    again.account_for(1)
    again.trial_done()
    sessions = json.loads((tmp_path / "run.json").read_text())["sessions"]
    assert [s["trials_run"] for s in sessions] == [1, 1]
    again.account_for(1)  # nothing missing: nothing changes
    assert [s["trials_run"] for s in again.data["sessions"]] == [1, 1]


def test_bad_eval_arguments_are_named():
    with pytest.raises(ConfigError, match="unknown method"):
        EvalConfig(methods=("magic",))
    with pytest.raises(ConfigError, match="--workers"):
        EvalConfig(workers=0)


def test_the_default_is_the_papers_protocol_and_trials_overrides_it():
    # HOUSTON, HOUSTON verified and HOUSTON compensated 224 each, Open Loop (and compensated) and
    # No Sim Data 56, Shared and Depth-Based 28.
    assert len(EvalConfig(suite="single").trials_to_run()) == 3 * 224 + 2 * 56 + 56 + 28 + 28
    assert len(EvalConfig(suite="single", trials=1).trials_to_run()) == 6 * 56 + 28 + 28
    # Multi and unseen: the first method and the verified one.
    assert len(EvalConfig(suite="unseen").trials_to_run()) == 2 * 3 * 28
    assert len(EvalConfig(suite="multi").trials_to_run()) == 2 * 10
    assert len(EvalConfig(suite="multi", methods=("open_loop", "shared_xy")).trials_to_run()) == 10
    with pytest.raises(ConfigError, match="--trials"):
        EvalConfig(trials=0)


def _write_run(out, seed, successes):
    store = ResultStore(out)
    for c in range(28):
        ok = c < successes
        store.append(
            {
                "key": f"single/open_loop/c{c:02d}/PSM1/n1/p0",
                "suite": "single",
                "method": "open_loop",
                "config_id": c,
                "giver": "PSM1",
                "needle_id": 1,
                "index": 0,
                "repeat": 1,
                "success": ok,
                "failure_mode": None if ok else "Y",
                "failure_phase": None if ok else "check",
                "handovers": int(ok),
                "sim_s_per_handover": 4.0,
                "wall_s": 2.0,
            }
        )
    (out / "run.json").write_text(json.dumps({"seed": seed, "sessions": []}))


@pytest.mark.slow
def test_eval_report_rewrites_the_report_beside_a_second_run_without_running(tmp_path, capsys):
    first, second = tmp_path / "seed0", tmp_path / "seed1"
    _write_run(first, 0, 14)
    _write_run(second, 1, 17)
    assert main(["eval", "report", "--out", str(first), "--compare", str(second)]) == 0
    assert "28 trials in" in capsys.readouterr().out
    report = (first / "report.md").read_text()
    assert "| Open Loop | sim | 14/28 | 50.0 |" in report
    assert "| Open Loop | 14/28 | 50.0 | 17/28 | 60.7 | +3 | +10.7 | ✓ |" in report
    assert len(_lines(first / RESULTS)) == 28  # nothing ran
    assert main(["eval", "report", "--out", str(first), "--compare", str(tmp_path / "none")]) == 2
    assert "not a run directory" in capsys.readouterr().err
    assert main(["eval", "report", "--out", str(tmp_path / "empty")]) == 2
    assert "holds no finished trials" in capsys.readouterr().err


@pytest.mark.slow
def test_ctrl_c_on_eval_is_one_line_and_exit_130(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "houston.server.cli", "eval", "single", "--out", str(tmp_path / "run")]
    cmd += ["--trials", "1", "--workers", "2", "--methods", "open_loop", "--record", "none"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    deadline = time.monotonic() + 120
    results = tmp_path / "run" / "results.jsonl"
    while time.monotonic() < deadline and not (results.exists() and results.read_text().strip()):
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("eval single")]
    assert "Traceback" not in err and "houston: interrupted" in err and len(lines) <= 1, err


def test_a_lab_looks_run_takes_no_trials_drawn_in_another_look(tmp_path):
    from houston.sim.look import LAB_A, LAB_B

    RunFile(tmp_path / "lab", EvalConfig(look=LAB_A))
    RunFile(tmp_path / "lab", EvalConfig(look=LAB_A))  # the same look resumes
    for other in (EvalConfig(), EvalConfig(look=LAB_B)):
        with pytest.raises(ConfigError, match="same seed and look"):
            RunFile(tmp_path / "lab", other)
    with pytest.raises(ConfigError, match="same seed and look"):
        RunFile(tmp_path / "pybullet", EvalConfig())
        RunFile(tmp_path / "pybullet", EvalConfig(look=LAB_A))
    assert EvalConfig(look=LAB_A).sim_options().look == LAB_A


def test_a_run_from_before_looks_resumes_as_pybullet(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({"seed": 0, "sessions": []}))
    RunFile(tmp_path, EvalConfig())


def test_a_run_with_a_labs_weights_says_so_and_takes_no_trials_with_others(tmp_path):
    from houston.control.methods import WeightSet
    from houston.perception.segnet import NO_SIM_WEIGHTS, shipped_weights
    from houston.server.eval.report.markdown import bench_line
    from houston.sim.look import LAB_A

    labs = EvalConfig(look=LAB_A, weights=WeightSet(segmentation=shipped_weights(NO_SIM_WEIGHTS)))
    RunFile(tmp_path, labs)
    with pytest.raises(ConfigError, match="same seed and look"):
        RunFile(tmp_path, EvalConfig(look=LAB_A))
    line = bench_line(labs.run_identity())
    assert "look 11" in line and NO_SIM_WEIGHTS in line
    assert "shipped weights" in bench_line(EvalConfig().run_identity()) and "pybullet" in bench_line({})
