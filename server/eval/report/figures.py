"""The report's plots: matplotlib figures of a run's records beside the paper's."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from houston.server.eval.paper import MULTI_N_MAX, PAPER_TABLE_ONE
from houston.server.eval.report.aggregate import METHOD_LABELS, Line, chain_row, table_one_lines, table_two
from houston.server.stats import FAILURE_MODES
from houston.sim.configurations import N_CONFIGURATIONS

__all__ = [
    "CONFIG_COLOURS",
    "MODE_COLOURS",
    "PAPER_HATCH",
    "PHASE_COLOURS",
    "PHASE_GROUPS",
    "ROW_LABELS",
    "figures",
    "save_figures",
]

PHASE_GROUPS = {
    "presentation": ("start", "acquire", "present", "position", "reacquire"),
    "grasp": ("grasp", "correct", "descend", "close", "verify", "look"),
    "release + check": ("release", "check"),
}

# Every figure is laid out by matplotlib's constrained layout with its legend outside
# the axes; labels are short or horizontal so that none overlaps another (tests check the
# rendered bounding boxes).
MODE_COLOURS = {"P": "#4c72b0", "X": "#dd8452", "Y": "#55a868"}
PHASE_COLOURS = ("#4c72b0", "#dd8452", "#55a868")
CONFIG_COLOURS = {"towards": "#4c72b0", "away": "#dd8452"}
ROW_LABELS = ("toward, at end", "toward, 30° in", "away, at end", "away, 30° in")
PAPER_HATCH = "///"


def figures(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The report's figures by file stem (matplotlib Figures, not yet saved)."""
    import matplotlib

    matplotlib.use("Agg")
    single = [r for r in records if r["suite"] == "single"]
    methods = [m for m in METHOD_LABELS if any(r["method"] == m for r in single)]
    made: dict[str, Any] = {}
    if methods:
        made["success_by_configuration"] = _configuration_figure(single, methods)
        made["failure_modes"] = _failure_figure(single, methods)
    lines = table_one_lines(records)
    if lines:
        made["success_vs_paper"] = _forest_figure(lines)
    phased = [r for r in single if r.get("phase_s")]
    if phased and methods:
        made["time_per_phase"] = _phase_figure(
            phased, [m for m in methods if any(r["method"] == m for r in phased)]
        )
    multi = table_two(records)
    if any(multi.values()):
        made["handover_counts"] = _chain_figure(multi)
    return made


def save_figures(out: Path, records: list[dict[str, Any]]) -> list[Path]:
    """Save the report's figures into `out` as STEM.png; returns their paths."""
    import matplotlib.pyplot as plt

    made: list[Path] = []
    for name, fig in figures(records).items():
        fig.savefig(out / f"{name}.png", dpi=110)
        plt.close(fig)
        made.append(out / f"{name}.png")
    return made


def _configuration_figure(single: list[dict[str, Any]], methods: list[str]) -> Any:
    import matplotlib.pyplot as plt
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    cmap = plt.get_cmap("RdYlGn").with_extremes(bad="#d9d9d9")
    fig, axes = plt.subplots(
        len(methods), 1, figsize=(7.5, 1.75 * len(methods) + 0.9), squeeze=False, layout="constrained"
    )
    for i, (ax, method) in enumerate(zip(axes[:, 0], methods, strict=True)):
        mine = [r for r in single if r["method"] == method]
        grid = np.full((4, 7), np.nan)
        for cid in range(N_CONFIGURATIONS):
            cell = [r["success"] for r in mine if r["config_id"] == cid]
            row, col = cid // 7, cid % 7
            if cell:
                grid[row, col] = np.mean(cell)
            ax.text(
                col,
                row,
                f"{sum(cell)}/{len(cell)}" if cell else "–",
                ha="center",
                va="center",
                fontsize=7,
                color="white" if cell and not 0.2 < np.mean(cell) < 0.85 else "black",
            )
        ax.imshow(np.ma.masked_invalid(grid), vmin=0, vmax=1, cmap=cmap, aspect="auto")
        k = sum(r["success"] for r in mine)
        ax.set_title(f"{METHOD_LABELS[method]}: {k}/{len(mine)} succeeded", fontsize=9)
        ax.set_yticks(range(4), ROW_LABELS, fontsize=8)
        ax.set_xticks(range(7), [f"{30 * k}°" for k in range(7)], fontsize=8)
        if i == len(methods) - 1:
            ax.set_xlabel(
                "ω: rotation about the wire's tangent (cell: successes / trials, grey: not run)", fontsize=8
            )
    key = ScalarMappable(Normalize(0.0, 1.0), cmap)
    fig.colorbar(key, ax=axes[:, 0].tolist(), label="success rate (colour key)", shrink=0.8)
    return fig


def _failure_figure(single: list[dict[str, Any]], methods: list[str]) -> Any:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    fig, ax = plt.subplots(figsize=(7.5, 0.7 * len(methods) + 1.4), layout="constrained")
    ticks, labels = [], []
    top = 1.0
    for i, method in enumerate(methods):
        mine = [r for r in single if r["method"] == method]
        ours = [100 * sum(r["failure_mode"] == m for r in mine) / len(mine) for m in FAILURE_MODES]
        bars: list[tuple[float, list[float], str, str]] = [
            (i - 0.2, ours, "", f"{len(mine) - sum(r['success'] for r in mine)}/{len(mine)}")
        ]
        paper = PAPER_TABLE_ONE.get((method, None, 1))
        if paper is not None:
            share = [100 * f / paper.total for f in paper.failures]
            bars.append((i + 0.2, share, PAPER_HATCH, f"{sum(paper.failures)}/{paper.total}"))
        for y, values, hatch, total in bars:
            left = 0.0
            for mode, value in zip(FAILURE_MODES, values, strict=True):
                ax.barh(
                    y,
                    value,
                    left=left,
                    height=0.36,
                    color=MODE_COLOURS[mode],
                    hatch=hatch,
                    edgecolor="white" if hatch else MODE_COLOURS[mode],
                    alpha=0.6 if hatch else 1.0,
                )
                left += value
            ax.text(left + 1, y, total, va="center", fontsize=7)
            top = max(top, left)
        ticks.append(i)
        labels.append(METHOD_LABELS[method])
    ax.set_yticks(ticks, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, top * 1.2 + 5)
    ax.set_xlabel("failed trials, % of the method's trials (text: failures / trials)")
    handles = [Patch(color=MODE_COLOURS[m], label=f"{m}") for m in FAILURE_MODES]
    handles += [
        Patch(facecolor="#888888", label="this run (upper bar)"),
        Patch(
            facecolor="#888888", hatch=PAPER_HATCH, edgecolor="white", alpha=0.6, label="paper (lower bar)"
        ),
    ]
    fig.legend(handles=handles, loc="outside right upper", fontsize=8, title="failure mode", title_fontsize=8)
    ax.set_title("Failure modes: P presentation, X / Y grasp positioning along x / y", fontsize=9)
    return fig


def _forest_figure(lines: list[Line]) -> Any:
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(7.5, 0.38 * len(lines) + 1.3), layout="constrained")
    for i, line in enumerate(lines):
        s = line.ours
        ax.errorbar(
            100 * s.rate,
            i - 0.12,
            xerr=[[100 * (s.rate - s.low)], [100 * (s.high - s.rate)]],
            fmt="o",
            color="#4c72b0",
            capsize=3,
            markersize=5,
        )
        if line.paper is not None:
            p = line.paper
            ax.errorbar(
                100 * p.rate,
                i + 0.12,
                xerr=[[max(0.0, 100 * p.rate - p.low)], [max(0.0, p.high - 100 * p.rate)]],
                fmt="D",
                color="#c44e52",
                mfc="white",
                capsize=3,
                markersize=5,
            )
    ax.set_yticks(range(len(lines)), [line.label for line in lines], fontsize=8)
    for tick, line in zip(ax.get_yticklabels(), lines, strict=True):
        if line.paper_within is False:
            tick.set_color("#c44e52")
    ax.invert_yaxis()
    ax.set_xlim(-2, 102)
    ax.set_xlabel("success, % (bars: exact 95% interval)")
    ax.grid(axis="x", alpha=0.3)
    handles = [
        Line2D([], [], marker="o", color="#4c72b0", label="this run"),
        Line2D([], [], marker="D", color="#c44e52", mfc="white", label="paper (dVRK)"),
        Line2D([], [], color="none", label="red label: paper\noutside our interval"),
    ]
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    ax.set_title("Table I success rates beside the paper's", fontsize=9)
    return fig


def _phase_figure(single: list[dict[str, Any]], methods: list[str]) -> Any:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 0.5 * len(methods) + 1.3), layout="constrained")
    left = np.zeros(len(methods))
    for (group, phases), colour in zip(PHASE_GROUPS.items(), PHASE_COLOURS, strict=True):
        means = np.array(
            [
                np.mean([sum(r["phase_s"].get(p, 0.0) for p in phases) for r in single if r["method"] == m])
                for m in methods
            ]
        )
        ax.barh(range(len(methods)), means, left=left, height=0.6, color=colour, label=group)
        left += means
    for i, m in enumerate(methods):
        walls = [r["wall_s"] for r in single if r["method"] == m and "wall_s" in r]
        note = f"{left[i]:.1f} sim s" + (f", {np.mean(walls):.1f} wall s" if walls else "")
        ax.text(left[i] * 1.01 + 0.05, i, note, va="center", fontsize=7)
    ax.set_yticks(range(len(methods)), [METHOD_LABELS[m] for m in methods], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, max(float(left.max()), 1e-3) * 1.45)
    ax.set_xlabel("simulated s per trial, mean (text: total, and wall s per trial)")
    fig.legend(loc="outside right upper", fontsize=8, title="phase", title_fontsize=8)
    ax.set_title("Where a trial's simulated time goes", fontsize=9)
    return fig


def _chain_figure(multi: dict[str, list[dict[str, Any]]]) -> Any:
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    names = [n for n, trials in multi.items() if trials]
    fig, axes = plt.subplots(
        len(names), 1, figsize=(7.5, 2.1 * len(names) + 0.8), squeeze=False, layout="constrained"
    )
    for ax, name in zip(axes[:, 0], names, strict=True):
        start, label, paper = chain_row(name)
        ours = [(r["handovers"], r["failure_mode"]) for r in multi[name]]
        theirs = [(n, f) for n, _, f in paper.trials] if paper is not None else []
        width = max(len(ours), len(theirs))
        for values, offset, hatch, alpha in ((ours, -0.2, "", 1.0), (theirs, 0.2, PAPER_HATCH, 0.6)):
            for k, (n, mode) in enumerate(values):
                ax.bar(
                    k + offset,
                    n,
                    width=0.38,
                    color=CONFIG_COLOURS.get(start, "#888888"),
                    hatch=hatch,
                    edgecolor="white" if hatch else None,
                    alpha=alpha,
                )
                ax.text(k + offset, n + 1, mode or "–", ha="center", va="bottom", fontsize=7)
        ax.axhline(MULTI_N_MAX, color="black", lw=0.8, ls=":")
        ax.set_ylim(0, MULTI_N_MAX * 1.25)
        ax.set_xticks(range(width), [f"trial {k + 1}" for k in range(width)], fontsize=8)
        ax.set_ylabel("handovers", fontsize=8)
        ax.set_title(
            f"{label} (dotted: N_max = {MULTI_N_MAX}; letter: failure mode)",
            fontsize=9,
        )
    handles = [
        Patch(facecolor="#888888", label="this run (left bar)"),
        Patch(
            facecolor="#888888", hatch=PAPER_HATCH, edgecolor="white", alpha=0.6, label="paper (right bar)"
        ),
    ]
    fig.legend(handles=handles, loc="outside right upper", fontsize=8)
    return fig
