"""The markdown of the report's tables: Table I and II beside the paper's, a second run beside
this one, and the footer on time."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from houston.server.eval.paper import PAPER_TABLE_ONE, PAPER_TABLE_TWO, PaperLine
from houston.server.eval.report.aggregate import (
    Line,
    chain_row,
    chain_summary,
    comparison,
    table_two,
    within,
)
from houston.server.stats import FAILURE_MODES, ChainSummary

__all__ = [
    "INSIDE",
    "OUTSIDE",
    "bench_line",
    "comparison_markdown",
    "footer",
    "table_one_markdown",
    "table_two_markdown",
]

INSIDE, OUTSIDE = "✓", "✗"


def _per_handover(trials: list[dict[str, Any]], seconds: Callable[[dict[str, Any]], float]) -> float:
    """Seconds per handover over trials, weighted by their handovers (as the paper's Towards
    average is); NaN if none was done."""
    done = sum(r["handovers"] for r in trials)
    return sum(seconds(r) * r["handovers"] for r in trials) / done if done else float("nan")


def _num(value: float, digits: int = 2) -> str:
    return "-" if not np.isfinite(value) else f"{value:.{digits}f}"


def _time(mean: float, std: float) -> str:
    return "-" if not np.isfinite(mean) else f"{mean:.2f} ± {0.0 if not np.isfinite(std) else std:.2f}"


def _mark(inside: bool | None) -> str:
    return "" if inside is None else (INSIDE if inside else OUTSIDE)


def _ours_row(line: Line) -> str:
    s = line.ours
    fails = " | ".join(str(s.failures[m]) for m in FAILURE_MODES)
    return (
        f"| {line.label} | sim | {s.successes}/{s.total} | {100 * s.rate:.1f} | {100 * s.low:.1f} "
        f"| {100 * s.high:.1f} | {_time(s.time_mean_s, s.time_std_s)} | {_num(s.wall_mean_s)} | {fails} "
        f"| {_mark(line.paper_within)} |"
    )


def _paper_row(p: PaperLine) -> str:
    star = " †" if p.derived else ""
    fails = " | ".join(str(f) for f in p.failures)
    return (
        f"|  | paper{star} | {p.successes}/{p.total} | {p.percent:.1f} | {p.low:.1f} | {p.high:.1f} "
        f"| {_time(p.time_mean_s, p.time_std_s)} |  | {fails} |  |"
    )


def table_one_markdown(lines: list[Line]) -> list[str]:
    rows = [
        "| Line | Source | Successes / Total | % Success | 95% CI low | 95% CI high | Completion time (s) "
        "| Wall s | P | X | Y | Paper within our 95% CI |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for line in lines:
        rows.append(_ours_row(line))
        if line.paper is not None:
            rows.append(_paper_row(line.paper))
    ran = {line.key for line in lines}
    missing = [p.label for key, p in PAPER_TABLE_ONE.items() if key not in ran and not p.derived]
    fewer = [
        f"{line.label} ({line.ours.total} < {line.paper.total})"
        for line in lines
        if line.paper is not None and line.ours.total < line.paper.total
    ]
    notes = [
        "",
        "sim: this run (completion time in simulated seconds, and the wall seconds the same successful "
        "trials took); paper: the paper's Table I on the dVRK (completion time in real seconds). "
        f"{INSIDE}: the paper's success rate (its successes / total) lies inside our exact "
        f"(Clopper–Pearson) 95% interval; {OUTSIDE}: it lies outside. "
        "† not a printed line: the sum of the paper's two HOUSTON lines (interval computed from the counts).",
    ]
    if fewer:
        notes += ["", "Fewer trials than the paper's (wider intervals): " + "; ".join(fewer) + "."]
    if missing:
        notes += ["", "Lines of the paper's Table I this run did not run: " + "; ".join(missing) + "."]
    return rows + notes


def _chain_cells(trials: Iterable[tuple[int, float, str | None]], width: int) -> list[str]:
    cells = [f"{n} / {t:.2f} / {f or '-'}" for n, t, f in trials]
    return cells + [""] * (width - len(cells))


def table_two_markdown(multi: dict[str, list[dict[str, Any]]]) -> list[str]:
    ran = {name: trials for name, trials in multi.items() if trials}
    width = max([len(v) for v in ran.values()] + [len(p.trials) for p in PAPER_TABLE_TWO.values()])
    rows = [
        "| Start | Source | "
        + " | ".join(f"Trial {i + 1} Num / Time / F" for i in range(width))
        + " | Avg. Num | Avg. T/H (s) | Avg. wall s/H | Per-handover success % (95% CI) "
        "| Paper within our 95% CI |",
        "|---|---|" + "---|" * (width + 5),
    ]
    for name, trials in ran.items():
        ours = chain_summary(trials)
        _, label, paper = chain_row(name)
        cells = _chain_cells(
            ((r["handovers"], r["sim_s_per_handover"], r["failure_mode"]) for r in trials), width
        )
        num = np.mean([r["handovers"] for r in trials])
        tph = _per_handover(trials, lambda r: r["sim_s_per_handover"])
        wph = _per_handover(trials, lambda r: r.get("wall_s", float("nan")) / max(r["handovers"], 1))
        inside = None if paper is None or not ours.attempts else within(paper.summary().rate, ours)
        rows.append(
            f"| {label} | sim | " + " | ".join(cells) + f" | {num:.2f} | {_num(tph)} "
            f"| {_num(wph)} | {_rate_ci(ours)} | {_mark(inside)} |"
        )
        if paper is not None:
            rows.append(
                "|  | paper | "
                + " | ".join(_chain_cells(paper.trials, width))
                + f" | {paper.avg_num:.2f} | {paper.avg_time_s:.2f} |  | {_rate_ci(paper.summary())} |  |"
            )
    return [
        *rows,
        "",
        "Num: handovers done (the trial stops at the first failure or after N_max); Time: seconds per "
        "handover (sim: simulated; paper: real); F: the failure mode. Averages of T/H are weighted by "
        "handovers (as the paper's Towards average is). Per-handover success: handovers done / "
        "(handovers done + chains that ended in a failure), each handover a Bernoulli trial, with its "
        f"exact 95% interval; {INSIDE} / {OUTSIDE}: the paper's per-handover rate lies inside / outside "
        "ours.",
    ]


def _rate_ci(s: ChainSummary) -> str:
    if not s.attempts:
        return "-"
    return f"{100 * s.rate:.1f} ({100 * s.low:.1f}–{100 * s.high:.1f})"


def comparison_markdown(
    records: list[dict[str, Any]],
    run: dict[str, Any],
    other: list[dict[str, Any]],
    other_run: dict[str, Any],
    other_dir: Path,
) -> list[str]:
    rows = comparison(records, other)
    seed_a, seed_b = run.get("seed", "?"), other_run.get("seed", "?")
    lines = [
        "## A second run beside this one",
        "",
        f"This run: seed {seed_a}, {len(records)} trials. Second run: `{other_dir}`, seed {seed_b}, "
        f"{len(other)} trials. Seeds draw the scenes (cable error, noise, needle pose); the difference "
        "shows how much a figure moves between draws.",
    ]
    if "seed" in run and seed_a == seed_b:
        lines += ["", f"Both runs used seed {seed_a}: they drew the same scenes, so this is no second draw."]
    lines += [
        "",
        "| Line | This run | % | Second run | % | Δ successes | Δ (pp) | Second within this run's 95% CI |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        a, b = r["this"], r["second"]
        cells = [
            "-" if a is None else f"{a['successes']}/{a['total']}",
            "-" if a is None else f"{100 * a['rate']:.1f}",
            "-" if b is None else f"{b['successes']}/{b['total']}",
            "-" if b is None else f"{100 * b['rate']:.1f}",
        ]
        if "delta_pp" in r:
            ds = r["delta_successes"]
            cells += [
                "n/a (totals differ)" if ds is None else f"{ds:+d}",
                f"{r['delta_pp']:+.1f}",
                _mark(r["second_within"]),
            ]
        else:
            cells += ["-", "-", ""]
        lines.append(f"| {r['label']} | " + " | ".join(cells) + " |")
    moved = [(abs(r["delta_pp"]), r["label"]) for r in rows if "delta_pp" in r]
    if moved:
        top = max(moved)
        median = float(np.median([m for m, _ in moved]))
        lines += [
            "",
            f"Over {len(moved)} lines in both runs the success rate moved by {median:.1f} percentage "
            f"points (median), at most {top[0]:.1f} ({top[1]}).",
        ]
    a_multi, b_multi = table_two(records), table_two(other)
    pairs = [
        (name, a_multi[name], b_multi.get(name)) for name in a_multi if a_multi[name] and b_multi.get(name)
    ]
    if pairs:
        lines += ["", "| Table II start | This run avg. Num | Second run avg. Num | Δ |", "|---|---|---|---|"]
        for name, ta, tb in pairs:
            na, nb = np.mean([r["handovers"] for r in ta]), np.mean([r["handovers"] for r in tb or []])
            lines.append(f"| {chain_row(name)[1]} | {na:.2f} | {nb:.2f} | {nb - na:+.2f} |")
    return [*lines, ""]


def bench_line(run: dict[str, Any]) -> str:
    """What the trials' cameras showed, which networks saw it and which bench file the controller
    was told (the run's look, weights and bench)."""
    look = run.get("look")
    drawn = (
        "pybullet's renderer (the look perception was trained on)"
        if look is None
        else f"the lab bench stand-in: the ray caster's look {look['seed']} ({look['renderer']})"
    )
    weights = run.get("weights")
    named = (
        "the shipped weights"
        if not weights
        else ", ".join(f"{k} {v}" for k, v in weights.items() if v is not None) + " (the rest shipped)"
    )
    told = f"; the controller told the bench file {run['bench']}" if run.get("bench") else ""
    return f"Cameras drawn by {drawn}; networks: {named}{told}."


def footer(records: list[dict[str, Any]], run: dict[str, Any]) -> str:
    """The line on time: wall time, trials per minute and simulated s per wall s per worker."""
    sessions = run.get("sessions", [])
    elapsed = sum(s["elapsed_s"] for s in sessions)
    trials_run = sum(s["trials_run"] for s in sessions)
    sim_s = sum(r["sim_s_per_handover"] * max(r["handovers"], 1) for r in records)
    wall_trials = sum(r.get("wall_s", 0.0) for r in records)
    per_min = 60 * trials_run / elapsed if elapsed > 0 else float("nan")
    workers = ", ".join(str(s["workers"]) for s in sessions) or "?"
    return (
        f"Wall time {elapsed / 60:.1f} min over {len(sessions)} command(s) ({trials_run} trials run, "
        f"workers: {workers}): {per_min:.2f} trials per minute. Simulated {sim_s / 60:.1f} min in "
        f"{wall_trials / 60:.1f} min of trial wall time: {sim_s / max(wall_trials, 1e-9):.2f} simulated s "
        "per wall s per worker."
    )
