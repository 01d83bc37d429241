"""The evaluation report: DIR/report.md, DIR/results.json and plots, from DIR/results.jsonl.

Table I (single handovers per method, HOUSTON per direction, unseen needles) and Table II
(multiple handovers), each line beside the paper's (`PAPER_TABLE_ONE`, `PAPER_TABLE_TWO`,
transcribed from the paper) with a mark where the paper's rate lies outside our 95% interval;
a check of the simulator's faithfulness (the Open Loop rate against the paper's 50%); plots;
optionally a second run (another seed's scene draws) beside this one; a footer with wall time,
trials per minute and the simulated-to-wall ratio.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from houston.control.methods import METHODS
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.server.eval.plan import MULTI_CONFIGS, MULTI_N_MAX, MULTI_TRIALS, UNSEEN_NEEDLES
from houston.server.stats import (
    FAILURE_MODES,
    ChainSummary,
    SuccessSummary,
    clopper_pearson,
    summarize_chains,
    summarize_single,
)
from houston.sim.configurations import N_CONFIGURATIONS

METHOD_LABELS = {name: m.label for name, m in METHODS.items()}
DIRECTION = {ARM_NAMES[0]: "Left to Right", ARM_NAMES[1]: "Right to Left"}
PHASE_GROUPS = {
    "presentation": ("start", "acquire", "present", "position", "reacquire"),
    "grasp": ("grasp", "correct", "close", "verify"),
    "release + check": ("release", "check"),
}
INSIDE, OUTSIDE = "✓", "✗"

# A line of Table I: method, giver (None: both directions together), needle id.
LineKey = tuple[str, str | None, int]


@dataclass(frozen=True)
class PaperLine:
    """A line of the paper's Table I as printed: successes / total, % success, 95% interval
    (%), completion time on the robot (s, mean ± std), failures P / X / Y. `derived`: not a
    printed line but the sum of printed ones."""

    label: str
    successes: int
    total: int
    percent: float
    low: float
    high: float
    time_mean_s: float
    time_std_s: float
    failures: tuple[int, int, int]
    derived: bool = False

    @property
    def rate(self) -> float:
        """The rate the paper's counts give (its printed % can differ in the last digit)."""
        return self.successes / self.total


@dataclass(frozen=True)
class PaperChains:
    """A line of the paper's Table II: per trial (handovers, s per handover, failure mode or
    None), and the printed averages (handovers, s per handover)."""

    label: str
    trials: tuple[tuple[int, float, str | None], ...]
    avg_num: float
    avg_time_s: float

    def summary(self) -> ChainSummary:
        return summarize_chains([n for n, _, _ in self.trials], [f is not None for _, _, f in self.trials])


def _paper_table_one() -> dict[LineKey, PaperLine]:
    # Table I of the paper ("Single Handover Physical Experiments", tab:single_handover_results),
    # transcribed as printed; times are seconds on the dVRK. Its 96.3% for 108/112 is printed so
    # (108/112 = 96.4%); the marks use the counts.
    left, right = ARM_NAMES
    printed: dict[LineKey, PaperLine] = {
        ("open_loop", None, 1): PaperLine("Open Loop", 28, 56, 50.0, 36.3, 63.7, 14.85, 2.43, (0, 0, 28)),
        ("shared_xy", None, 1): PaperLine(
            "Shared (x, y) Grasp Policy", 2, 28, 7.1, 0.9, 23.5, 19.41, 4.23, (0, 0, 26)
        ),
        ("no_sim_data", None, 1): PaperLine("No Sim Data", 53, 56, 94.6, 85.1, 98.9, 24.58, 3.39, (3, 0, 0)),
        ("depth_based", None, 1): PaperLine(
            "Depth-Based Presentation", 6, 28, 21.4, 8.3, 41.0, 32.61, 7.42, (22, 0, 0)
        ),
        ("houston", left, 1): PaperLine(
            "HOUSTON (Left to Right)", 108, 112, 96.3, 91.1, 99.0, 21.45, 3.08, (4, 0, 0)
        ),
        ("houston", right, 1): PaperLine(
            "HOUSTON (Right to Left)", 108, 112, 96.3, 91.1, 99.0, 23.93, 3.20, (1, 0, 3)
        ),
        ("houston", right, 2): PaperLine(
            "HOUSTON (Right to Left, Needle 2)", 26, 28, 92.9, 76.5, 99.1, 23.79, 2.55, (1, 0, 1)
        ),
        ("houston", right, 3): PaperLine(
            "HOUSTON (Right to Left, Needle 3)", 25, 28, 89.3, 71.8, 97.7, 23.15, 3.46, (3, 0, 0)
        ),
        ("houston", right, 4): PaperLine(
            "HOUSTON (Right to Left, Needle 4)", 21, 28, 75.0, 55.1, 89.3, 23.44, 4.13, (5, 0, 2)
        ),
    }
    # The paper prints no line for HOUSTON over both directions: the sum of its two lines.
    parts = [printed[("houston", g, 1)] for g in ARM_NAMES]
    k, n = sum(p.successes for p in parts), sum(p.total for p in parts)
    low, high = clopper_pearson(k, n)
    both = PaperLine(
        "HOUSTON (both directions)",
        k,
        n,
        round(100 * k / n, 1),
        round(100 * low, 1),
        round(100 * high, 1),
        float("nan"),
        float("nan"),
        (
            sum(p.failures[0] for p in parts),
            sum(p.failures[1] for p in parts),
            sum(p.failures[2] for p in parts),
        ),
        derived=True,
    )
    return {("houston", None, 1): both, **printed}


PAPER_TABLE_ONE: dict[LineKey, PaperLine] = _paper_table_one()

# Table II of the paper ("Multiple Handover Physical Experiments", tab:multi_handover_results),
# N_max = 50: Num / Time (s per handover) / F per trial, and its printed averages. (The printed
# Towards T/H, 26.56, is the handover-weighted mean of the trials' times; the Away one, 25.13,
# matches neither that, 25.18, nor the plain mean, 25.23.)
PAPER_TABLE_TWO: dict[str, PaperChains] = {
    "away": PaperChains(
        "Away config.",
        ((12, 25.40, "Y"), (45, 25.34, "P"), (23, 25.42, "P"), (35, 24.71, "P"), (16, 25.28, "X")),
        26.20,
        25.13,
    ),
    "towards": PaperChains(
        "Towards config.",
        ((50, 26.57, None), (50, 26.76, None), (50, 27.00, None), (20, 25.08, "Y"), (23, 26.48, "P")),
        38.60,
        26.56,
    ),
}
PAPER_OPEN_LOOP = PAPER_TABLE_ONE[("open_loop", None, 1)].rate
FAITHFUL_OPEN_LOOP_MIN = 0.35
FAITHFUL_OPEN_LOOP_MAX = 0.65
FAITHFUL_OPEN_LOOP_Y_SHARE = 2 / 3
FAITHFUL_DEPTH_P_SHARE = 0.5


@dataclass(frozen=True)
class Line:
    """A line of our Table I: its key, label, our summary and the paper's line (if any)."""

    key: LineKey
    label: str
    ours: SuccessSummary
    paper: PaperLine | None

    @property
    def paper_within(self) -> bool | None:
        """Whether the paper's rate lies inside our 95% interval (None: no paper line)."""
        return None if self.paper is None else within(self.paper.rate, self.ours)


def within(rate: float, s: SuccessSummary | ChainSummary) -> bool:
    """The marking rule: `rate` lies inside the interval [low, high] of `s`."""
    return bool(s.low <= rate <= s.high)


def line_label(key: LineKey) -> str:
    method, giver, needle = key
    label = METHOD_LABELS.get(method, method)
    if needle != 1:
        return f"{label} ({DIRECTION.get(giver or '', 'both directions')}, Needle {needle})"
    return label if giver is None else f"{label} ({DIRECTION.get(giver, giver)})"


def _line_groups(records: list[dict[str, Any]]) -> list[tuple[LineKey, list[dict[str, Any]]]]:
    single = [r for r in records if r["suite"] == "single"]
    groups: list[tuple[LineKey, list[dict[str, Any]]]] = []
    for method in [*METHOD_LABELS, *sorted({r["method"] for r in single} - set(METHOD_LABELS))]:
        mine = [r for r in single if r["method"] == method]
        if mine:
            groups.append(((method, None, 1), mine))
        if method == "houston":
            for giver in DIRECTION:
                part = [r for r in mine if r["giver"] == giver]
                if part:
                    groups.append(((method, giver, 1), part))
    unseen = [r for r in records if r["suite"] == "unseen"]
    for needle, giver, method in sorted({(r["needle_id"], r["giver"], r["method"]) for r in unseen}):
        part = [r for r in unseen if (r["needle_id"], r["giver"], r["method"]) == (needle, giver, method)]
        groups.append(((method, giver, needle), part))
    return groups


def table_one_lines(records: list[dict[str, Any]]) -> list[Line]:
    """Lines of Table I, each with the paper's line where it has one."""
    return [
        Line(key, line_label(key), summarize_single(line_label(key), part), PAPER_TABLE_ONE.get(key))
        for key, part in _line_groups(records)
    ]


def table_one(records: list[dict[str, Any]]) -> list[SuccessSummary]:
    """Rows of Table I: each method over both directions, HOUSTON per direction, unseen needles."""
    return [line.ours for line in table_one_lines(records)]


def table_two(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """Multiple-handover trials per method and start configuration, keyed `METHOD/START` (START:
    towards / away), in pass order; HOUSTON's first, then the others that ran chains."""
    multi = [r for r in records if r["suite"] == "multi"]
    methods = sorted({r["method"] for r in multi}, key=lambda m: (m != "houston", m))
    return {
        f"{m}/{name}": sorted(
            (r for r in multi if r["method"] == m and r["config_id"] == cid), key=lambda r: r["index"]
        )
        for m in methods or ["houston"]
        for name, cid in MULTI_CONFIGS.items()
    }


def chain_row(key: str) -> tuple[str, str, PaperChains | None]:
    """A Table II key's start configuration, its label and the paper's line (the paper ran
    HOUSTON's chains only)."""
    method, start = key.split("/", 1)
    label = f"{start.capitalize()} config." + (
        "" if method == "houston" else f" ({METHOD_LABELS.get(method, method)})"
    )
    return start, label, PAPER_TABLE_TWO.get(start) if method == "houston" else None


def chain_summary(trials: list[dict[str, Any]]) -> ChainSummary:
    """Per-handover success of multiple-handover trials."""
    return summarize_chains([r["handovers"] for r in trials], [not r["success"] for r in trials])


def _per_handover(trials: list[dict[str, Any]], seconds: Callable[[dict[str, Any]], float]) -> float:
    """Seconds per handover over trials, weighted by their handovers (as the paper's Towards
    average is); NaN if none was done."""
    done = sum(r["handovers"] for r in trials)
    return sum(seconds(r) * r["handovers"] for r in trials) / done if done else float("nan")


def _share(part: int, whole: int) -> str:
    return f"{100 * part / whole:.0f}%" if whole else "-"


def faithfulness(records: list[dict[str, Any]]) -> str:
    """The sim check, against the robot's baselines (docs/calibration.md): Open Loop should
    succeed about as often as on the real dVRK (50%, `PAPER_OPEN_LOOP`; faithful within
    `FAITHFUL_OPEN_LOOP_MIN`..`FAITHFUL_OPEN_LOOP_MAX`) and miss along y as it did there (at
    least `FAITHFUL_OPEN_LOOP_Y_SHARE` of its failures Y), and Depth-Based should fail mostly in
    presentation (more than `FAITHFUL_DEPTH_P_SHARE` of its failures P). Each check says met or
    missed, and what a miss asks of the simulator."""
    single = [r for r in records if r["suite"] == "single"]
    ol = [r for r in single if r["method"] == "open_loop"]
    if not ol:
        return "No Open Loop trials in this run, so the simulator's cable-error model was not checked."
    rate = sum(r["success"] for r in ol) / len(ol)
    if rate > FAITHFUL_OPEN_LOOP_MAX:
        verdict = (
            f"too weak: Open Loop succeeds far more often than the paper's {100 * PAPER_OPEN_LOOP:.0f}%; "
            "the simulator's positioning error must be raised (fix the simulator, never the numbers)"
        )
    elif rate < FAITHFUL_OPEN_LOOP_MIN:
        verdict = (
            f"too strong: Open Loop fails far more often than the paper's {100 * PAPER_OPEN_LOOP:.0f}%; "
            "the simulator's positioning error must be lowered"
        )
    else:
        verdict = f"plausible: within reach of the paper's {100 * PAPER_OPEN_LOOP:.0f}% on the real dVRK"
    lines = [f"Open Loop succeeded in {100 * rate:.1f}% of {len(ol)} trials; the cable-error model is"]
    lines[0] += f" {verdict}."
    failed = [r for r in ol if not r["success"]]
    y = sum(r.get("failure_mode") == "Y" for r in failed)
    met = bool(failed) and y / len(failed) >= FAITHFUL_OPEN_LOOP_Y_SHARE
    lines.append(
        f"Of its {len(failed)} failures {y} were Y ({_share(y, len(failed))}; on the robot all 28 were Y,"
        f" and at least {100 * FAITHFUL_OPEN_LOOP_Y_SHARE:.0f}% is asked): "
        + ("met." if met else "missed: the simulated arm does not err along the robot's axis.")
    )
    depth = [r for r in single if r["method"] == "depth_based"]
    if depth:
        failed = [r for r in depth if not r["success"]]
        p = sum(r.get("failure_mode") == "P" for r in failed)
        met = bool(failed) and p / len(failed) > FAITHFUL_DEPTH_P_SHARE
        lines.append(
            f"Depth-Based Presentation failed {len(failed)} of {len(depth)} trials, {p} in presentation"
            f" ({_share(p, len(failed))}; the paper's 22 failures were all P): "
            + ("met." if met else "missed: its failures are not mostly presentation failures.")
        )
    return " ".join(lines)


@dataclass(frozen=True)
class HoldCheckAgreement:
    """The controller's own hold check against the scorer, over the single handovers whose
    check ran (the giver had opened): how many, how many agreed, and the two ways to disagree."""

    checked: int
    agreed: int
    false_alarms: int  # the needle was held; the check said it was not
    missed_drops: int  # the needle was not held; the check said it was
    held: int = 0  # the needle was held (the scorer's success)

    @property
    def rate(self) -> float:
        return self.agreed / self.checked if self.checked else float("nan")


HOLD_CHECK_PHASES = ("check", "done")  # a failed trial's phase when its check ran


def hold_check_agreement(records: list[dict[str, Any]]) -> HoldCheckAgreement:
    """`HoldCheckAgreement` over the single-handover trials (every method; trials recorded
    without the controller's verdict are left out)."""
    single = [r for r in records if r["suite"] == "single" and "perceived_success" in r]
    ran = [r for r in single if r["success"] or r.get("failure_phase") in HOLD_CHECK_PHASES]
    false_alarms = sum(r["success"] and not r["perceived_success"] for r in ran)
    missed = sum(not r["success"] and r["perceived_success"] for r in ran)
    held = sum(bool(r["success"]) for r in ran)
    return HoldCheckAgreement(len(ran), len(ran) - false_alarms - missed, false_alarms, missed, held)


def hold_check_markdown(agreement: HoldCheckAgreement) -> str:
    """One paragraph on the hold check's agreement with the scorer."""
    a = agreement
    if not a.checked:
        return "No single handover reached the hold check."
    low, high = clopper_pearson(a.agreed, a.checked)
    return (
        f"The controller's hold check (after the giver opens) agreed with the scorer in {a.agreed} of the"
        f" {a.checked} single handovers that reached it ({100 * a.rate:.1f}%, 95% CI {100 * low:.1f}–"
        f"{100 * high:.1f}): it called {a.false_alarms} held needles dropped and {a.missed_drops} dropped"
        f" needles held (held needles called held: {_ratio(a.held - a.false_alarms, a.held)}; dropped"
        f" needles called dropped: {_ratio(a.checked - a.held - a.missed_drops, a.checked - a.held)})."
        " A false alarm ends a chain that was fine; a missed drop lets it go on without the needle."
    )


def _ratio(part: int, whole: int) -> str:
    return f"{part} of {whole} ({100 * part / whole:.1f}%)" if whole else "none to check"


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


def load_run(directory: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The records and run.json of a run directory (for `compare`)."""
    from houston.server.recordings.results import RESULTS, RUN, ResultStore, read_run_json

    directory = Path(directory)
    if not (directory / RESULTS).exists():
        raise ConfigError(f"--compare {directory}: no {RESULTS} there, so it is not a run directory")
    run_file = directory / RUN
    run = read_run_json(run_file) if run_file.exists() else {}
    return ResultStore(directory).records(), run


def comparison(records: list[dict[str, Any]], other: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Table I line by line for this run and a second one: successes, totals, rates and the
    differences (second minus this), and whether the second's rate lies inside this run's
    95% interval."""
    mine = {line.key: line.ours for line in table_one_lines(records)}
    theirs = {line.key: line.ours for line in table_one_lines(other)}
    rows = []
    for key in [*mine, *(k for k in theirs if k not in mine)]:
        a, b = mine.get(key), theirs.get(key)
        row: dict[str, Any] = {"key": list(key), "label": line_label(key)}
        for name, s in (("this", a), ("second", b)):
            row[name] = None if s is None else {"successes": s.successes, "total": s.total, "rate": s.rate}
        if a is not None and b is not None:
            row["delta_pp"] = 100 * (b.rate - a.rate)
            row["delta_successes"] = b.successes - a.successes if a.total == b.total else None
            row["second_within"] = within(b.rate, a)
        rows.append(row)
    return rows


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
    plots = _plots(out, records)
    text = [
        "# HOUSTON evaluation in simulation",
        "",
        f"Produced by `{command}` ({len(records)} trials).",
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
    text += ["---", "", _footer(records, run)]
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
    (out / "results.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    return out / "report.md"


@dataclass(frozen=True)
class Target:
    """A figure the project aims for: its label, the figure measured (None: this run has no
    trials for it), the bound, and whether it is met."""

    label: str
    measured: float | None
    bound: str
    met: bool | None


# The project's targets beyond the paper (issue 15): success rates as fractions, chain lengths in
# handovers, the wall time of `houston eval all` in minutes.
TARGET_SINGLE = {"houston": 0.96, "houston_verified": 0.99}
TARGET_UNSEEN = 0.90
TARGET_CHAIN_AVG = 26.0
TARGET_FULL_CHAINS = 8
TARGET_EVAL_MIN = 30.0
TARGET_HOLD_CHECK = 0.99


def _rate_target(label: str, trials: list[dict[str, Any]], bound: float) -> Target:
    """A success-rate target over `trials` (not run if there are none)."""
    rate = float(np.mean([r["success"] for r in trials])) if trials else None
    return Target(label, rate, f">= {100 * bound:.0f}%", None if rate is None else rate >= bound)


def targets(records: list[dict[str, Any]], run: dict[str, Any]) -> list[Target]:
    """Each target with the run's figure for it."""
    single = [r for r in records if r["suite"] == "single"]
    unseen = [r for r in records if r["suite"] == "unseen" and r["method"] == "houston"]
    out = [
        _rate_target(f"{METHOD_LABELS.get(m, m)} single", [r for r in single if r["method"] == m], bound)
        for m, bound in TARGET_SINGLE.items()
    ] + [
        _rate_target(f"HOUSTON unseen needle {n}", [r for r in unseen if r["needle_id"] == n], TARGET_UNSEEN)
        for n in UNSEEN_NEEDLES
    ]
    multi = [r for r in records if r["suite"] == "multi"]
    chains = [r["handovers"] for r in multi if r["method"] == "houston"]
    avg = float(np.mean(chains)) if chains else None
    out.append(
        Target(
            "Table II, HOUSTON avg. handovers",
            avg,
            f">= {TARGET_CHAIN_AVG:.0f}",
            None if avg is None else avg >= TARGET_CHAIN_AVG,
        )
    )
    verified = [r["handovers"] for r in multi if r["method"] == "houston_verified"]
    full = sum(n >= MULTI_N_MAX for n in verified) if verified else None
    out.append(
        Target(
            f"Table II, HOUSTON verified chains of {MULTI_N_MAX}",
            None if full is None else float(full),
            f">= {TARGET_FULL_CHAINS} of {len(MULTI_CONFIGS) * MULTI_TRIALS}",
            None if full is None else full >= TARGET_FULL_CHAINS,
        )
    )
    hold = hold_check_agreement(records)
    dropped = hold.checked - hold.held
    for label, part, whole in (
        ("Hold check: held needles called held", hold.held - hold.false_alarms, hold.held),
        ("Hold check: dropped needles called dropped", dropped - hold.missed_drops, dropped),
    ):
        rate = part / whole if whole else None
        out.append(
            Target(
                label,
                rate,
                f">= {100 * TARGET_HOLD_CHECK:.0f}%",
                None if rate is None else rate >= TARGET_HOLD_CHECK,
            )
        )
    suites = {r["suite"] for r in records}
    elapsed = sum(s["elapsed_s"] for s in run.get("sessions", [])) / 60
    whole = suites == {"single", "multi", "unseen"} and elapsed > 0
    out.append(
        Target(
            "`houston eval all` wall (min)",
            elapsed if whole else None,
            f"<= {TARGET_EVAL_MIN:.0f}",
            elapsed <= TARGET_EVAL_MIN if whole else None,
        )
    )
    return out


def targets_markdown(found: list[Target]) -> list[str]:
    """The targets as a table: figure, bound, met / missed / not run."""
    rows = ["| Target | This run | Bound | |", "|---|---|---|---|"]
    for t in found:
        if t.measured is None:
            value = "not run"
        elif "%" in t.bound:
            value = f"{100 * t.measured:.1f}%"
        else:
            value = f"{t.measured:.1f}"
        verdict = "" if t.met is None else ("met" if t.met else "missed")
        rows.append(f"| {t.label} | {value} | {t.bound} | {verdict} |")
    return rows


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


# Plots. Every figure is laid out by matplotlib's constrained layout with its legend outside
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


def _plots(out: Path, records: list[dict[str, Any]]) -> list[Path]:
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
