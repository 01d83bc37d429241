"""`houston bench console`'s report from its timings (the run itself is a CLI job), and the time
breakdown of a handover from its timeline."""

import pytest

from houston.server.bench.console import ConsoleBenchResult, HandoverTiming
from houston.server.bench.console_timing import OTHER, PhaseTime, Timeline, breakdown, merged


def test_the_report_has_a_row_per_condition_a_line_per_handover_and_its_targets():
    runs = {
        "idle": [HandoverTiming(5, "handover 1/1: done", 11.0, 125.0, 0.02, 12.0, 0)],
        "2 CPU hogs": [
            HandoverTiming(5, "handover 1/1: done", 14.0, 120.0, 0.05, 11.5, 0, (0.4, 0.6)),
            HandoverTiming(12, "handover 1/1: failed", 19.0, 110.0, 0.3, 11.0, 2, (1.5,)),
        ],
    }
    lines = ConsoleBenchResult(runs, browser=True).lines()
    assert "shown in Chromium" in lines[0]
    assert "| idle | 1/1 | 11.0 (11.0) | 125 | 0.020 | 12.0 | 0 | - |" in lines
    assert "| 2 CPU hogs | 1/2 | 16.5 (19.0) | 110 | 0.300 | 11.0 | 2 | 1.50 |" in lines
    assert sum("configuration" in line for line in lines) == 3
    targets = [line for line in lines if line.startswith("target: ")]
    # The wall target is over the handovers done (a failure's length is the controller's).
    assert [t.rsplit(", ", 1)[1] for t in targets] == ["met", "met", "met", "missed", "missed"], targets
    assert "(idle, " in targets[0] and "14.0 s" in targets[1] and "1.50 s" in targets[4]


def test_a_dropout_over_the_gap_target_misses_it_and_no_browser_says_clicks_were_not_measured():
    runs = {"idle": [HandoverTiming(5, "handover 1/1: done", 11.0, 125.0, 0.31, 12.0, 0)]}
    lines = ConsoleBenchResult(runs, browser=False).lines()
    targets = [line for line in lines if line.startswith("target: ")]
    assert targets[1].endswith("0.310 s, missed") and targets[2].endswith(": 0, met"), targets
    assert targets[3] == "target: the page takes a click: not measured (no browser)"


def test_the_breakdown_splits_each_phase_into_its_calls_and_the_rest():
    timeline = Timeline()
    timeline.phase("acquire", 10.0)
    timeline.phase("acquire", 10.5)  # a repeat changes nothing
    timeline.phase("present", 12.0)
    timeline.add("arm motion", 10.2, 11.2)
    timeline.add("camera reads", 11.5, 12.5)  # across the phase change: split between them
    timeline.add("ONNX inference", 13.0, 13.25)
    phases = breakdown(timeline, 10.0, 14.0)
    assert [p.phase for p in phases] == ["acquire", "present"]
    acquire, present = phases
    assert acquire.wall_s == pytest.approx(2.0) and present.wall_s == pytest.approx(2.0)
    assert acquire.seconds["arm motion"] == pytest.approx(1.0)
    assert acquire.seconds["camera reads"] == pytest.approx(0.5)
    assert acquire.seconds[OTHER] == pytest.approx(0.5)
    assert present.seconds["camera reads"] == pytest.approx(0.5)
    assert present.seconds["ONNX inference"] == pytest.approx(0.25)
    assert present.seconds[OTHER] == pytest.approx(1.25)
    both = merged([*phases, PhaseTime("acquire", 1.0, {c: 0.25 for c in acquire.seconds})])
    assert [p.phase for p in both] == ["acquire", "present"]
    assert both[0].wall_s == pytest.approx(3.0) and both[0].seconds["arm motion"] == pytest.approx(1.25)


def test_the_report_shows_where_the_time_goes_per_phase_and_in_all():
    phases = (
        PhaseTime(
            "acquire", 2.0, {"arm motion": 1.0, "camera reads": 0.5, "ONNX inference": 0.0, OTHER: 0.5}
        ),
        PhaseTime(
            "grasp", 4.0, {"arm motion": 3.0, "camera reads": 0.5, "ONNX inference": 0.25, OTHER: 0.25}
        ),
    )
    runs = {"idle": [HandoverTiming(5, "handover 1/1: done", 6.0, 125.0, 0.02, 12.0, 0, (), phases)]}
    lines = ConsoleBenchResult(runs, browser=False).lines()
    assert "| idle | acquire | 2.00 | 1.00 | 0.50 | 0.00 | 0.50 |" in lines
    assert "| idle | all | 6.00 | 4.00 | 1.00 | 0.25 | 0.75 |" in lines


def test_a_condition_with_no_handover_done_says_so():
    runs = {"idle": [HandoverTiming(5, "handover 1/1: failed", 30.0, 125.0, 0.02, 12.0, 0)]}
    targets = [
        line for line in ConsoleBenchResult(runs, browser=False).lines() if line.startswith("target: ")
    ]
    assert targets[0] == "target: a handover from the button <= 15 s (idle): none done"
