"""`houston bench console`'s report from its timings (the run itself is a CLI job)."""

from houston.server.runs.bench_console import ConsoleBenchResult, HandoverTiming, cpu_hogs


def test_the_report_has_a_row_per_condition_and_a_line_per_handover():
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


def test_cpu_hogs_come_and_go():
    import os

    before = len(os.listdir("/proc"))
    with cpu_hogs(2):
        assert len(os.listdir("/proc")) >= before + 2
