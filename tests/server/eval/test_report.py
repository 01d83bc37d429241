"""The evaluation report: Table I and II from records beside the paper's, the CI marks, the
faithfulness check, a second run beside the first, plots a reader can read."""

import itertools
import json

import pytest
from matplotlib.text import Text

from houston.core.errors import ConfigError
from houston.server.eval.report import (
    INSIDE,
    OUTSIDE,
    comparison,
    faithfulness,
    figures,
    hold_check_agreement,
    hold_check_markdown,
    table_one,
    table_one_lines,
    table_two,
    write_report,
)
from houston.server.recordings.results import RUN, ResultStore

RUN_JSON = {"seed": 0, "sessions": [{"suite": "all", "workers": 2, "elapsed_s": 120.0, "trials_run": 145}]}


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
        "perceived_success": success,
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


def _open_loop(successes, n=28):
    return [_record("open_loop", c, "PSM1", c < successes, None if c < successes else "Y") for c in range(n)]


def test_table_one_rows():
    rows = {s.label: s for s in table_one(_records())}
    assert (rows["HOUSTON"].successes, rows["HOUSTON"].total) == (54, 56)
    assert rows["HOUSTON (Left to Right)"].total == 28 and rows["HOUSTON"].failures["Y"] == 2
    assert rows["Open Loop"].failures["X"] == 6
    assert rows["HOUSTON (Right to Left, Needle 4)"].successes == 20
    assert rows["HOUSTON"].wall_mean_s == 6.0


def test_table_two_orders_trials_by_pass():
    multi = table_two(_records())
    assert [r["handovers"] for r in multi["houston/towards"]] == [12, 50, 50, 50, 50]
    assert multi["houston/away"] == []


def test_faithfulness_flags_an_open_loop_that_is_too_good():
    assert "too weak" in faithfulness(_records())  # 50/56 open-loop successes
    half = [_record("open_loop", c, "PSM1", c % 2 == 0, None if c % 2 == 0 else "Y") for c in range(28)]
    assert "plausible" in faithfulness(half)
    worst = [_record("open_loop", c, "PSM1", c < 5, None if c < 5 else "Y") for c in range(28)]
    assert "too strong" in faithfulness(worst)


def test_faithfulness_checks_the_axis_of_open_loop_misses_and_depth_based_presentation():
    def run(ol_modes, depth_modes):
        ol = [_record("open_loop", c, "PSM1", m is None, m) for c, m in enumerate(ol_modes)]
        depth = [_record("depth_based", c, "PSM1", m is None, m) for c, m in enumerate(depth_modes)]
        return faithfulness(ol + depth)

    along_y = run([None] * 14 + ["Y"] * 10 + ["X"] * 4, ["P"] * 20 + ["X"] * 8)
    assert "14 were Y" not in along_y and "10 were Y (71%" in along_y
    assert along_y.count("met.") == 2 and "missed" not in along_y
    along_x = run([None] * 14 + ["Y"] * 9 + ["X"] * 5, ["P"] * 14 + ["X"] * 14)
    assert "9 were Y (64%" in along_x and along_x.count("missed") == 2


@pytest.mark.slow
def test_the_mark_says_whether_the_paper_lies_inside_our_interval(tmp_path):
    # 14/28: our interval 30.6-69.4% holds the paper's 50%; 27/28: 81.7-99.9% does not.
    inside = {line.key: line for line in table_one_lines(_open_loop(14))}[("open_loop", None, 1)]
    outside = {line.key: line for line in table_one_lines(_open_loop(27))}[("open_loop", None, 1)]
    assert inside.paper_within is True and outside.paper_within is False
    edge = table_one_lines(_open_loop(28, 28))[0]  # 100%: 87.7-100%, the paper's 50% is out
    assert edge.paper_within is False
    for records, mark in ((_open_loop(14), INSIDE), (_open_loop(27), OUTSIDE)):
        text = write_report(tmp_path, records, RUN_JSON, "x").read_text()
        ours = next(row for row in text.splitlines() if row.startswith("| Open Loop | sim |"))
        assert ours.endswith(f"| {mark} |")
        paper = text.splitlines()[text.splitlines().index(ours) + 1]
        assert paper.startswith("|  | paper | 28/56 | 50.0 | 36.3 | 63.7 | 14.85 ± 2.43 |")


@pytest.mark.slow
def test_the_report_files(tmp_path):
    path = write_report(tmp_path, _records(), RUN_JSON, "houston eval all --out X")
    text = path.read_text()
    assert "| HOUSTON | sim | 54/56 | 96.4 |" in text and "houston eval all --out X" in text
    assert "| 3.00 ± 0.00 | 6.00 |" in text  # simulated completion time beside wall seconds
    assert "|  | paper † | 216/224 | 96.4 | 93.1 | 98.4 |" in text
    assert "Table II" in text and "|  | paper | 50 / 26.57 / - |" in text
    assert "72.50 trials per minute" in text
    assert "Lines of the paper's Table I this run did not run: Shared (x, y) Grasp Policy" in text
    for png in ("success_by_configuration", "failure_modes", "time_per_phase", "handover_counts"):
        assert (tmp_path / f"{png}.png").stat().st_size > 1000
    assert (tmp_path / "success_vs_paper.png").exists()
    data = json.loads((tmp_path / "results.json").read_text())
    assert len(data["trials"]) == len(_records()) and data["table_one"][0]["label"] == "HOUSTON"
    assert data["table_one"][0]["paper"]["successes"] == 216 and data["table_one"][0]["paper_within"] is True


def _run_dir(path, records, seed):
    store = ResultStore(path)
    for r in records:
        store.append(r)
    (path / RUN).write_text(json.dumps({"seed": seed, "sessions": []}))
    return path


@pytest.mark.slow
def test_a_second_run_beside_the_first(tmp_path):
    first = _open_loop(14) + [_record("houston", c, "PSM1", c < 20) for c in range(28)]
    second = _open_loop(20) + [_record("houston", c, "PSM1", c < 20) for c in range(28)]
    second += [_record("depth_based", c, "PSM1", False, "P") for c in range(28)]
    other = _run_dir(tmp_path / "seed1", second, 1)
    text = write_report(tmp_path, first, {"seed": 0}, "x", compare=other).read_text()
    section = text[text.index("## A second run beside this one") :]
    assert f"`{other}`, seed 1" in section
    assert "| Open Loop | 14/28 | 50.0 | 20/28 | 71.4 | +6 | +21.4 | ✗ |" in section
    assert "| HOUSTON (Left to Right) | 20/28 | 71.4 | 20/28 | 71.4 | +0 | +0.0 | ✓ |" in section
    assert "| Depth-Based Presentation | - | - | 0/28 | 0.0 | - | - |  |" in section
    assert "at most 21.4 (Open Loop)" in section
    rows = {tuple(r["key"]): r for r in comparison(first, second)}
    assert rows[("open_loop", None, 1)]["delta_successes"] == 6
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["compare"]["run"]["seed"] == 1 and len(data["compare"]["lines"]) == len(rows)
    same = write_report(tmp_path, first, {"seed": 1}, "x", compare=other).read_text()
    assert "Both runs used seed 1" in same
    with pytest.raises(ConfigError, match="not a run directory"):
        write_report(tmp_path, first, {"seed": 0}, "x", compare=tmp_path / "nowhere")


def _drawn_texts(fig):
    """Every text the figure draws (tick labels only inside the axis' view)."""
    ticks, texts = set(), []
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            low, high = sorted(axis.get_view_interval())
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                labels = (tick.label1, tick.label2)
                ticks |= {id(t) for t in labels}
                if low - 1e-9 <= tick.get_loc() <= high + 1e-9:
                    texts += [t for t in labels if t.get_visible() and t.get_text().strip()]
    others = fig.findobj(Text)
    return texts + [t for t in others if id(t) not in ticks and t.get_visible() and t.get_text().strip()]


@pytest.mark.slow
def test_plots_have_no_overlapping_text_and_legends_outside_the_axes():
    records = _records() + _open_loop(14)
    records += [
        _record(m, c, "PSM1", c % 3 > 0, "Y") for m in ("shared_xy", "depth_based") for c in range(28)
    ]
    made = figures(records)
    assert set(made) == {
        "success_by_configuration",
        "failure_modes",
        "success_vs_paper",
        "time_per_phase",
        "handover_counts",
    }
    for name, fig in made.items():
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        boxes = [(t.get_text(), t.get_window_extent(renderer)) for t in _drawn_texts(fig)]
        clashes = [(a, b) for (a, ba), (b, bb) in itertools.combinations(boxes, 2) if ba.overlaps(bb)]
        assert not clashes, f"{name}: overlapping text {clashes[:3]}"
        page = fig.bbox
        cut = [
            t
            for t, b in boxes
            if b.x0 < page.x0 - 1 or b.x1 > page.x1 + 1 or b.y0 < page.y0 - 1 or b.y1 > page.y1 + 1
        ]
        assert not cut, f"{name}: text outside the figure {cut}"
        legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
        assert legends or name == "success_by_configuration", f"{name}: no colour key"
        for legend in legends:
            box = legend.get_window_extent(renderer)
            assert not any(box.overlaps(ax.get_window_extent(renderer)) for ax in fig.axes), name
    colorbars = [ax for ax in made["success_by_configuration"].axes if ax.get_label() == "<colorbar>"]
    assert colorbars, "the success grid needs its colour key"


def test_hold_check_agreement_counts_both_ways_of_disagreeing_over_trials_that_reached_it():
    def trial(success, perceived, phase):
        r = _record("houston", 0, "PSM1", success, None if success else "Y")
        return r | {"perceived_success": perceived, "failure_phase": None if success else phase}

    records = (
        [trial(True, True, None)] * 6
        + [trial(True, False, None)] * 2  # false alarms
        + [trial(False, True, "done")]  # a drop called held
        + [trial(False, False, "check")] * 3
        + [trial(False, False, "position")] * 4  # never reached the check
    )
    agreement = hold_check_agreement(records)
    counts = (agreement.checked, agreement.agreed, agreement.false_alarms, agreement.missed_drops)
    assert counts == (12, 9, 2, 1)
    text = hold_check_markdown(agreement)
    assert "9 of the 12" in text and "called 2 held needles dropped and 1 dropped" in text
    assert hold_check_markdown(hold_check_agreement([])) == "No single handover reached the hold check."


def test_targets_say_met_missed_or_not_run():
    from houston.server.eval.report import targets

    found = {t.label: t for t in targets(_records(), {})}
    assert found["HOUSTON single"].measured == pytest.approx(54 / 56) and found["HOUSTON single"].met is True
    assert found["HOUSTON verified single"].met is None  # not run
    assert found["HOUSTON unseen needle 4"].met is False  # 20 of 28
    assert found["HOUSTON unseen needle 4"].bound == ">= 85%"
    # c05 fails in both directions: 27 of 28 each, 96.4% >= 95%
    assert [found[f"HOUSTON single, {g} giving"].measured for g in ("PSM1", "PSM2")] == [27 / 28] * 2
    assert found["HOUSTON single, PSM2 giving"].met is True
    assert found["`houston eval all` wall (min)"].measured is None  # not every suite ran
    # Chains from Towards only: 12, 50, 50, 50, 50 (42.4 on average), one failure in 213 tried.
    towards, away = (
        found["Table II, HOUSTON avg. handovers, Towards"],
        found["Table II, HOUSTON avg. handovers, Away"],
    )
    assert towards.measured == pytest.approx(42.4) and towards.met is True and towards.bound == ">= 30"
    assert away.met is None and away.bound == ">= 26"
    per = found["Table II, HOUSTON per-handover success"]
    assert per.measured == pytest.approx(212 / 213) and per.met is True
    assert found["Table II, HOUSTON verified per-handover success"].met is None
