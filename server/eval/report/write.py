"""The report's files: DIR/report.md, DIR/results.json and plots, from a run's records; and the
records and run.json of a run directory."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path
from typing import Any

from houston.core.errors import ConfigError
from houston.server.eval.paper import MULTI_N_MAX
from houston.server.eval.report.aggregate import comparison, table_one_lines, table_two
from houston.server.eval.report.faithfulness import faithfulness
from houston.server.eval.report.figures import save_figures
from houston.server.eval.report.hold_check import hold_check_agreement, hold_check_markdown
from houston.server.eval.report.markdown import (
    bench_line,
    comparison_markdown,
    footer,
    table_one_markdown,
    table_two_markdown,
)
from houston.server.eval.report.targets import targets, targets_markdown
from houston.server.eval.report.why import why_lines
from houston.server.recordings.results import REPORT_RESULTS

__all__ = ["load_run", "write_report"]


def load_run(directory: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The records and run.json of a run directory (for `compare`)."""
    from houston.server.recordings.results import RESULTS, RUN, ResultStore, read_run_json

    directory = Path(directory)
    if not (directory / RESULTS).exists():
        raise ConfigError(f"--compare {directory}: no {RESULTS} there, so it is not a run directory")
    run_file = directory / RUN
    run = read_run_json(run_file) if run_file.exists() else {}
    return ResultStore(directory).records(), run


def write_report(
    out: Path,
    records: list[dict[str, Any]],
    run: dict[str, Any],
    command: str,
    compare: Path | None = None,
) -> Path:
    """Write report.md, results.json and the plots into `out`; returns the report's path.
    `compare`: a second run directory (another seed) to show beside this one."""
    out = Path(out)
    other = load_run(compare) if compare is not None else None
    lines_one = table_one_lines(records)
    multi = table_two(records)
    checked = faithfulness(records)
    hold_check = hold_check_agreement(records)
    plots = save_figures(out, records)
    text = [
        "# HOUSTON evaluation in simulation",
        "",
        f"Produced by `{command}` ({len(records)} trials).",
        "",
        bench_line(run),
        "",
        "## Table I: single handovers",
        "",
        *table_one_markdown(lines_one),
        "",
        "Failure modes as the paper defines them, decided by the scorer from ground truth"
        " (`houston.server.eval.failure_mode.classify`): P (the needle was lost, never grasped, or"
        " presented beyond the correction's reach of the planned grasp point), X / Y (the correction"
        " still needed across the wire at the close lies mostly along world x, pi_x's axis / y, pi_y's).",
        "",
    ]
    if any(multi.values()):
        text += [
            f"## Table II: multiple handovers (N_max = {MULTI_N_MAX})",
            "",
            *table_two_markdown(multi),
            "",
        ]
    text += ["## Targets", "", *targets_markdown(targets(records, run)), ""]
    text += ["## Simulator faithfulness", "", checked, ""]
    text += ["## Hold check", "", hold_check_markdown(hold_check), ""]
    text += [
        "## Why the failed trials failed",
        "",
        "The scorer's chain of evidence for each failed trial gives its cause (`houston eval why --out DIR`"
        " prints every trial's chain; the causes in `houston.server.eval.failure_cause`):",
        "",
        *why_lines(records, verbose=False),
        "",
    ]
    if other is not None and compare is not None:
        text += comparison_markdown(records, run, other[0], other[1], compare)
    if plots:
        text += ["## Plots", "", *[f"![{p.stem}]({p.name})" for p in plots], ""]
    failures = [r for r in records if not r["success"] and r.get("recording")]
    if failures:
        text += [f"## Recorded failures ({len(failures)})", ""]
        text += [
            f"- `{r['key']}`: {r['failure_mode']} in {r['failure_phase']} -> `{r['recording']}`"
            for r in failures[:50]
        ]
        text.append("")
    text += ["---", "", footer(records, run)]
    (out / "report.md").write_text("\n".join(text) + "\n")
    data: dict[str, Any] = {
        "command": command,
        "run": run,
        "table_one": [
            asdict(line.ours)
            | {
                "rate": line.ours.rate,
                "key": list(line.key),
                "paper": None if line.paper is None else asdict(line.paper) | {"rate": line.paper.rate},
                "paper_within": line.paper_within,
            }
            for line in lines_one
        ],
        "table_two": multi,
        "faithfulness": checked,
        "hold_check": asdict(hold_check),
        "trials": records,
    }
    if other is not None:
        data["compare"] = {"dir": str(compare), "run": other[1], "lines": comparison(records, other[0])}
    (out / REPORT_RESULTS).write_text(json.dumps(data, indent=1, default=float) + "\n")
    return out / "report.md"
