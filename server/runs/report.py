"""The evaluation report: DIR/report.md, DIR/results.json and plots, from DIR/results.jsonl.

Table I (single handovers per method, HOUSTON per direction, unseen needles), Table II
(multiple handovers), a check of the simulator's faithfulness (the Open Loop rate against the
paper's 50%), plots, and a footer with wall time, trials per minute and the simulated-to-wall
ratio.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from houston.control.methods import METHODS
from houston.core.bench import ARM_NAMES
from houston.server.runs.plan import MULTI_CONFIGS
from houston.server.runs.stats import FAILURE_MODES, SuccessSummary, summarize_single
from houston.sim.configurations import N_CONFIGURATIONS

PAPER_OPEN_LOOP = 0.50
FAITHFUL_OPEN_LOOP_MAX = 0.65
METHOD_LABELS = {name: m.label for name, m in METHODS.items()}
DIRECTION = {ARM_NAMES[0]: "Left to Right", ARM_NAMES[1]: "Right to Left"}
PHASE_GROUPS = {
    "presentation": ("start", "acquire", "present", "position"),
    "grasp": ("grasp", "correct", "close"),
    "release + check": ("release", "check"),
}


def _fmt_row(s: SuccessSummary) -> str:
    time = (
        "-"
        if np.isnan(s.time_mean_s)
        else f"{s.time_mean_s:.2f} ± {0 if np.isnan(s.time_std_s) else s.time_std_s:.2f}"
    )
    fails = " | ".join(str(s.failures[m]) for m in FAILURE_MODES)
    return (
        f"| {s.label} | {s.successes}/{s.total} | {100 * s.rate:.1f} | {100 * s.low:.1f} "
        f"| {100 * s.high:.1f} | {time} | {fails} |"
    )


def table_one(records: list[dict[str, Any]]) -> list[SuccessSummary]:
    """Rows of Table I: each method over both directions, HOUSTON per direction, unseen needles."""
    single = [r for r in records if r["suite"] == "single"]
    rows = []
    for method, label in METHOD_LABELS.items():
        mine = [r for r in single if r["method"] == method]
        if mine:
            rows.append(summarize_single(label, mine))
        if method == "houston":
            for giver, direction in DIRECTION.items():
                part = [r for r in mine if r["giver"] == giver]
                if part:
                    rows.append(summarize_single(f"{label} ({direction})", part))
    for needle in sorted({r["needle_id"] for r in records if r["suite"] == "unseen"}):
        part = [r for r in records if r["suite"] == "unseen" and r["needle_id"] == needle]
        label = f"{METHOD_LABELS.get(part[0]['method'], part[0]['method'])} (Right to Left, Needle {needle})"
        rows.append(summarize_single(label, part))
    return rows


def table_two(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Multiple-handover trials per start configuration (towards / away), in pass order."""
    multi = [r for r in records if r["suite"] == "multi"]
    return {
        name: sorted((r for r in multi if r["config_id"] == cid), key=lambda r: r["index"])
        for name, cid in MULTI_CONFIGS.items()
    }


def faithfulness(records: list[dict[str, Any]]) -> str:
    """The sim check: Open Loop should succeed about as often as on the real robot (50%,
    `PAPER_OPEN_LOOP`); above `FAITHFUL_OPEN_LOOP_MAX` the simulated arm is too precise and its
    cable error must be raised (docs/calibration.md)."""
    ol = [r for r in records if r["suite"] == "single" and r["method"] == "open_loop"]
    if not ol:
        return "No Open Loop trials in this run, so the simulator's cable-error model was not checked."
    rate = sum(r["success"] for r in ol) / len(ol)
    verdict = (
        f"too weak: Open Loop succeeds far more often than the paper's {100 * PAPER_OPEN_LOOP:.0f}%; "
        "the simulator's positioning error must be raised (fix the simulator, never the numbers)"
        if rate > FAITHFUL_OPEN_LOOP_MAX
        else f"plausible: within reach of the paper's {100 * PAPER_OPEN_LOOP:.0f}% on the real dVRK"
    )
    return (
        f"Open Loop succeeded in {100 * rate:.1f}% of {len(ol)} trials; the cable-error model is {verdict}."
    )


def write_report(out: Path, records: list[dict[str, Any]], run: dict[str, Any], command: str) -> Path:
    """Write report.md, results.json and the plots into `out`; returns the report's path."""
    out = Path(out)
    rows = table_one(records)
    multi = table_two(records)
    plots = _plots(out, records)
    lines = [
        "# HOUSTON evaluation in simulation",
        "",
        f"Produced by `{command}` ({len(records)} trials).",
        "",
        "## Table I: single handovers",
        "",
        "| Method | Successes / Total | % Success | 95% CI low | 95% CI high | Completion time (sim s) "
        "| P | X | Y |",
        "|---|---|---|---|---|---|---|---|---|",
        *[_fmt_row(s) for s in rows],
        "",
        "Failure modes as the paper defines them, decided by the scorer from ground truth: P (the needle was"
        " not presented for a grasp), X / Y (the receiver's jaws missed the wire along world x / y).",
        "",
    ]
    if any(multi.values()):
        lines += ["## Table II: multiple handovers (N_max = 50)", ""]
        width = max(len(v) for v in multi.values())
        lines.append(
            "| Start | "
            + " | ".join(f"Trial {i + 1} Num / Time / F" for i in range(width))
            + " | Avg. Num | Avg. T/H |"
        )
        lines.append("|---|" + "---|" * (width + 2))
        for name, trials in multi.items():
            if not trials:
                continue
            cells = [
                f"{r['handovers']} / {r['sim_s_per_handover']:.2f} / {r['failure_mode'] or '-'}"
                for r in trials
            ]
            cells += [""] * (width - len(cells))
            num = np.mean([r["handovers"] for r in trials])
            tph = np.mean([r["sim_s_per_handover"] for r in trials])
            lines.append(
                f"| {name.capitalize()} config. | " + " | ".join(cells) + f" | {num:.2f} | {tph:.2f} |"
            )
        lines.append("")
    lines += ["## Simulator faithfulness", "", faithfulness(records), ""]
    if plots:
        lines += ["## Plots", "", *[f"![{p.stem}]({p.name})" for p in plots], ""]
    failures = [r for r in records if not r["success"] and r.get("recording")]
    if failures:
        lines += [f"## Recorded failures ({len(failures)})", ""]
        lines += [
            f"- `{r['key']}`: {r['failure_mode']} in {r['failure_phase']} -> `{r['recording']}`"
            for r in failures[:50]
        ]
        lines.append("")
    lines += ["---", "", _footer(records, run)]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "results.json").write_text(
        json.dumps(
            {
                "command": command,
                "run": run,
                "table_one": [s.__dict__ | {"rate": s.rate} for s in rows],
                "table_two": multi,
                "faithfulness": faithfulness(records),
                "trials": records,
            },
            indent=1,
            default=float,
        )
        + "\n"
    )
    return out / "report.md"


def _footer(records: list[dict[str, Any]], run: dict[str, Any]) -> str:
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


def _plots(out: Path, records: list[dict[str, Any]]) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made: list[Path] = []
    single = [r for r in records if r["suite"] == "single"]
    methods = [m for m in METHOD_LABELS if any(r["method"] == m for r in single)]

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        fig.savefig(out / name, dpi=110)
        plt.close(fig)
        made.append(out / name)

    if methods:
        fig, axes = plt.subplots(len(methods), 1, figsize=(7, 2.2 * len(methods)), squeeze=False)
        for ax, method in zip(axes[:, 0], methods, strict=True):
            grid = np.full((4, 7), np.nan)
            for cid in range(N_CONFIGURATIONS):
                mine = [r["success"] for r in single if r["method"] == method and r["config_id"] == cid]
                if mine:
                    grid[cid // 7, cid % 7] = np.mean(mine)
            ax.imshow(grid, vmin=0, vmax=1, cmap="RdYlGn")
            ax.set_title(f"{METHOD_LABELS[method]}: success by configuration")
            ax.set_yticks(range(4), ["toward, end", "toward, 30°", "away, end", "away, 30°"])
            ax.set_xticks(range(7), [f"ω={30 * k}°" for k in range(7)])
        save(fig, "success_by_configuration.png")
        fig, ax = plt.subplots(figsize=(7, 3))
        bottom = np.zeros(len(methods))
        for mode in FAILURE_MODES:
            counts = np.array(
                [sum(r["failure_mode"] == mode for r in single if r["method"] == m) for m in methods]
            )
            ax.bar([METHOD_LABELS[m] for m in methods], counts, bottom=bottom, label=mode)
            bottom += counts
        ax.set_ylabel("failures")
        ax.legend(title="mode")
        ax.tick_params(axis="x", labelrotation=15)
        save(fig, "failure_modes.png")
    _phase_plot(records, methods, save, plt)
    multi = [r for r in records if r["suite"] == "multi"]
    if multi:
        fig, ax = plt.subplots(figsize=(6, 3))
        for name, cid in MULTI_CONFIGS.items():
            ax.hist(
                [r["handovers"] for r in multi if r["config_id"] == cid],
                bins=range(0, 52, 2),
                alpha=0.6,
                label=name,
            )
        ax.set_xlabel("handovers before failure (50 = none)")
        ax.set_ylabel("trials")
        ax.legend()
        save(fig, "handover_counts.png")
    return made


def _phase_plot(records: list[dict[str, Any]], methods: list[str], save: Callable, plt: Any) -> None:
    single = [r for r in records if r["suite"] == "single" and r.get("phase_s")]
    if not single or not methods:
        return
    fig, ax = plt.subplots(figsize=(7, 3))
    bottom = np.zeros(len(methods))
    for group, phases in PHASE_GROUPS.items():
        means = np.array(
            [
                np.mean(
                    [sum(r["phase_s"].get(p, 0.0) for p in phases) for r in single if r["method"] == m]
                    or [0.0]
                )
                for m in methods
            ]
        )
        ax.bar([METHOD_LABELS[m] for m in methods], means, bottom=bottom, label=group)
        bottom += means
    ax.set_ylabel("simulated s per trial")
    ax.legend()
    ax.tick_params(axis="x", labelrotation=15)
    save(fig, "time_per_phase.png")
