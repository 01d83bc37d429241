"""The evaluation report: Table I and II from records, the faithfulness check, plots."""

import json

from houston.server.runs.report import faithfulness, table_one, table_two, write_report


def _record(method, config_id, giver, success, mode=None, suite="single", needle=1, handovers=1, index=0):
    return {
        "key": f"{suite}/{method}/c{config_id}/{giver}/n{needle}/p{index}",
        "suite": suite,
        "method": method,
        "config_id": config_id,
        "giver": giver,
        "needle_id": needle,
        "index": index,
        "repeat": 50 if suite == "multi" else 1,
        "success": success,
        "failure_mode": mode,
        "failure_phase": None if success else "check",
        "handovers": handovers,
        "sim_s_per_handover": 3.0,
        "phase_s": {"acquire": 1.0, "grasp": 1.5, "check": 0.5},
        "wall_s": 6.0,
    }


def _records():
    rows = []
    for c in range(28):
        for g in ("PSM1", "PSM2"):
            rows.append(_record("houston", c, g, c != 5, None if c != 5 else "Y"))
            rows.append(_record("open_loop", c, g, c % 10 != 0, None if c % 10 else "X"))
    rows += [_record("houston", c, "PSM2", c < 20, None if c < 20 else "P", "unseen", 4) for c in range(28)]
    rows += [
        _record("houston", 0, "PSM1", i > 0, "Y" if i == 0 else None, "multi", 1, 50 if i else 12, i)
        for i in range(5)
    ]
    return rows


def test_table_one_rows():
    rows = {s.label: s for s in table_one(_records())}
    assert (rows["HOUSTON"].successes, rows["HOUSTON"].total) == (54, 56)
    assert rows["HOUSTON (Left to Right)"].total == 28 and rows["HOUSTON"].failures["Y"] == 2
    assert rows["Open Loop"].failures["X"] == 6
    assert rows["HOUSTON (Right to Left, Needle 4)"].successes == 20


def test_table_two_orders_trials_by_pass():
    multi = table_two(_records())
    assert [r["handovers"] for r in multi["towards"]] == [12, 50, 50, 50, 50] and multi["away"] == []


def test_faithfulness_flags_an_open_loop_that_is_too_good():
    assert "too weak" in faithfulness(_records())  # 50/56 open-loop successes
    half = [_record("open_loop", c, "PSM1", c % 2 == 0, None if c % 2 == 0 else "Y") for c in range(28)]
    assert "plausible" in faithfulness(half)


def test_the_report_files(tmp_path):
    run = {"seed": 0, "sessions": [{"suite": "all", "workers": 2, "elapsed_s": 120.0, "trials_run": 145}]}
    path = write_report(tmp_path, _records(), run, "houston eval all --out X")
    text = path.read_text()
    assert "| HOUSTON | 54/56 | 96.4 |" in text and "Table II" in text and "houston eval all --out X" in text
    assert "72.50 trials per minute" in text
    for png in ("success_by_configuration", "failure_modes", "time_per_phase", "handover_counts"):
        assert (tmp_path / f"{png}.png").stat().st_size > 1000
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["trials"]) == len(_records()) and data["table_one"][0]["label"] == "HOUSTON"
