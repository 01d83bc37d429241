"""`houston eval same`: two runs of the same trials compared trial by trial."""

import pytest

from houston.server.cli import main
from houston.server.eval.report.repeat import same_trials
from houston.server.recordings.results import ResultStore


def record(key, seed=1, success=True, sim_s=10.0, **extra):
    trial = {
        "suite": "single",
        "method": "houston",
        "key": key,
        "seed": seed,
        "config_id": 0,
        "giver": "PSM1",
    }
    outcome = {"needle_id": 1, "success": success, "handovers": int(success), "failure_mode": None}
    return trial | outcome | {"sim_s_per_handover": sim_s, "wall_s": 1.0} | extra


def test_trials_that_differ_only_in_how_they_were_run_are_identical():
    a = [
        record("t1", recording="recordings/t1.mcap", wall_s=3.0, in_hand=[]),
        record("t2"),
        record("t3", seed=2),
    ]
    # t1's in-hand poses recorded by one run only; t2's simulated time differs; t3: another seed
    b = [record("t1", wall_s=9.0), record("t2", sim_s=10.5), record("t3", seed=3)]
    same = same_trials(a, b)
    assert same.common == {"houston (single)": 2}
    assert same.identical == {"houston (single)": 1}
    assert same.differing == {"houston (single)": ["t2"]}
    assert not same.all_identical
    assert "| houston (single) | 2 | 1 |" in same.lines()


def test_the_command_says_so_and_fails_when_a_trial_ran_differently(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, records in ((a, [record("t1"), record("t2")]), (b, [record("t1", wall_s=7.0), record("t2")])):
        store = ResultStore(folder)
        for r in records:
            store.append(r)
    assert main(["eval", "same", "--out", str(a), "--compare", str(b)]) == 0
    assert "| houston (single) | 2 | 2 |" in capsys.readouterr().out
    ResultStore(b).append(record("t3", success=False))
    ResultStore(a).append(record("t3"))
    assert main(["eval", "same", "--out", str(a), "--compare", str(b)]) == 2
    captured = capsys.readouterr()
    assert "1 of 3 trials ran differently" in captured.err and "Traceback" not in captured.err


@pytest.mark.parametrize("args", [["--compare", "NONE"], []])
def test_a_missing_second_run_is_one_line(tmp_path, capsys, args):
    ResultStore(tmp_path / "a").append(record("t1"))
    argv = ["eval", "same", "--out", str(tmp_path / "a")] + [
        str(tmp_path / x) if x == "NONE" else x for x in args
    ]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
