"""`houston bench console`'s report from its timings (the run itself is a CLI job)."""

from houston.server.bench.console import ConsoleBenchResult, HandoverTiming


def test_the_report_has_a_row_per_condition_a_line_per_handover_and_its_targets():
    runs = {
        "idle": [HandoverTiming(5, "handover 1/1: done", 11.0, 125.0, 0.02, 12.0, 0)],
        "2 CPU hogs": [
            HandoverTiming(5, "handover 1/1: done", 14.0, 120.0, 0.05, 11.5, 0),
            HandoverTiming(12, "handover 1/1: failed", 16.0, 110.0, 0.3, 11.0, 2),
        ],
    }
    lines = ConsoleBenchResult(runs, browser=False).lines()
    assert "no browser attached" in lines[0]
    assert "| idle | 1/1 | 11.0 (11.0) | 125 | 0.020 | 12.0 | 0 |" in lines
    assert "| 2 CPU hogs | 1/2 | 15.0 (16.0) | 110 | 0.300 | 11.0 | 2 |" in lines
    assert sum("configuration" in line for line in lines) == 3
    targets = [line for line in lines if line.startswith("target: ")]
    assert len(targets) == 2
    assert targets[0].endswith("0.300 s, met") and targets[1].endswith(": 2, missed"), targets


def test_a_dropout_over_the_freshness_rule_misses_the_gap_target():
    runs = {"idle": [HandoverTiming(5, "handover 1/1: done", 11.0, 125.0, 1.2, 12.0, 0)]}
    lines = ConsoleBenchResult(runs, browser=False).lines()
    targets = [line for line in lines if line.startswith("target: ")]
    assert targets[0].endswith("1.200 s, missed") and targets[1].endswith(": 0, met"), targets
