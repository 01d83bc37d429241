"""The lab report of `houston lab --out OUT`: OUT/lab_summary.json (the workflow's steps and times, the
labels' tally, the networks' held-out figures, the lab's Table I lines, the zero-shot line, the
label curve, the targets) and OUT/README.md from it, beside a pybullet run, another lab and the
paper; the runs' own reports and the lab's segmentation weights copied beside them."""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Any

from houston.core.provenance import source_commit
from houston.server.datasets.mask_labels import MaskLabels
from houston.server.eval.failure_mode import FAILURE_MODES
from houston.server.eval.lab import (
    DONE,
    GRASP,
    LABELS,
    RUNS,
    TABLE_RUN,
    ZERO_SHOT_RUN,
    LabConfig,
    LabJournal,
    curve_run,
    lab_stages,
)
from houston.server.eval.paper import PAPER_TABLE_ONE
from houston.server.eval.report.aggregate import METHOD_LABELS, table_one_lines
from houston.server.recordings.results import REPORT_RESULTS, RESULTS, RUN, ResultStore
from houston.server.stats import SuccessSummary, summarize_single

__all__ = ["LAB_REPORT", "OPERATOR_S_PER_ACTION", "lab_summary", "write_lab_report"]

LAB_REPORT = "lab_summary.json"
# What an operator's action (an accept, a click on the wire, a brush stroke) is taken to cost a person, s.
OPERATOR_S_PER_ACTION = 3.0
# Issue 28's targets: HOUSTON's rate on the lab, another lab's within, 50 labels' within,
# the workflow's machine time and the operator's time.
HOUSTON_RATE_TARGET = 0.90
BESIDE_POINTS = 5.0
FEW_LABELS, FEW_LABELS_POINTS = 50, 3.0
WORKFLOW_MIN_TARGET = 120.0
OPERATOR_MIN_TARGET = 30.0
_RUN_FILES = ("report.md", REPORT_RESULTS, RUN)
# The zero-shot line (HOUSTON, the shipped weights) among a lab's Table I rows.
ZERO_SHOT, ZERO_SHOT_LABEL = "houston_zero_shot", "HOUSTON zero-shot (shipped weights)"


def _line(summary: SuccessSummary, key: list[Any]) -> dict[str, Any]:
    """A Table I line as results.json writes its own (`houston.server.eval.report.write`)."""
    return asdict(summary) | {"key": key}


def _records(data: Path, run: str) -> list[dict[str, Any]]:
    folder = data / RUNS / run
    return ResultStore(folder).records() if (folder / RESULTS).exists() else []


def _both_ways(lines: list[dict[str, Any]], method: str) -> dict[str, Any] | None:
    return next((ln for ln in lines if ln["key"] == [method, None, 1]), None)


def _busy_minutes(intervals: list[tuple[float, float]]) -> float:
    """Minutes covered by the union of (start, end) intervals in s (steps side by side once)."""
    total, reach = 0.0, float("-inf")
    for start, end in sorted(intervals):
        if end > reach:
            total += end - max(start, reach)
            reach = end
    return total / 60


def _stage_minutes(cfg: LabConfig, journal: LabJournal) -> dict[str, float]:
    """Wall minutes of the workflow (snapshots to grasp policies), of the label curve's own
    labels and fine-tunes, and of the evaluations: the time any of their steps' sessions ran."""
    curve_steps = {f"{kind}_{n}" for n in cfg.curve for kind in ("labels", "finetune")}
    parts: dict[str, list[tuple[float, float]]] = {"workflow": [], "curve": [], "evaluation": []}
    for stage in lab_stages(cfg):
        for step in stage:
            part = (
                "evaluation"
                if step.name.startswith("eval_")
                else "curve"
                if step.name in curve_steps
                else "workflow"
            )
            parts[part] += [(s["started"], s["ended"]) for s in journal.steps.get(step.name, [])]
    return {part: _busy_minutes(intervals) for part, intervals in parts.items()}


def _manifest(path: Path) -> dict[str, Any]:
    """The manifest (.json) beside weights `path` (.pt, or the manifest itself); {} if none."""
    path = path.with_suffix(".json")
    return json.loads(path.read_text()) if path.is_file() else {}


def lab_summary(cfg: LabConfig, data: Path, journal: LabJournal) -> dict[str, Any]:
    """What the lab's data folder and journal add up to (OUT/lab_summary.json)."""
    data = Path(data)
    steps = [
        {
            "name": step.name,
            "command": sessions[-1]["command"],
            "wall_min": sum(s["ended"] - s["started"] for s in sessions) / 60,
            "said": next((s["said"] for s in reversed(sessions) if s.get("outcome", DONE) == DONE), []),
            "commits": list(dict.fromkeys(s["commit"] for s in sessions)),
            "sessions": [s.get("outcome", DONE) for s in sessions],
        }
        for stage in lab_stages(cfg)
        for step in stage
        if (sessions := journal.steps.get(step.name))
    ]
    tally = MaskLabels(data / LABELS).tally() if (data / LABELS).is_dir() else None
    table_records = _records(data, TABLE_RUN)
    table = [_line(ln.ours, list(ln.key)) for ln in table_one_lines(table_records)]
    zero = _records(data, ZERO_SHOT_RUN)
    first_pass = [r for r in table_records if r["method"] == "houston" and r["index"] == 0]
    curve = []
    for n in (0, *cfg.curve, cfg.labels) if cfg.curve else ():
        records = first_pass if n == cfg.labels else _records(data, curve_run(n))
        if records:
            weights = _manifest(data / cfg.segmentation_weights(n)).get("iou_in_gripper_val") if n else None
            curve.append(
                {"labels": n, "iou": weights, "line": _line(summarize_single("HOUSTON", records), [])}
            )
    segmentation = _manifest(data / cfg.segmentation_weights(cfg.labels))
    minutes = _stage_minutes(cfg, journal)
    return {
        "name": cfg.name,
        "look": cfg.look,
        "config": {k: list(v) if isinstance(v, tuple) else v for k, v in vars(cfg).items()},
        "commit": source_commit(short=True),
        "steps": steps,
        "workflow_min": minutes["workflow"],
        "curve_min": minutes["curve"],
        "evaluation_min": minutes["evaluation"],
        "labels": None if tally is None else vars(tally),
        "operator_min": None if tally is None else tally.actions * OPERATOR_S_PER_ACTION / 60,
        "iou_before": segmentation.get("iou_in_gripper_val_before"),
        "iou": segmentation.get("iou_in_gripper_val"),
        "iou_no_sim": _manifest(data / cfg.no_sim_weights).get("iou_in_gripper_val"),
        "grasp": {
            p.stem.removeprefix("grasp_"): _manifest(p).get("val_accuracy")
            for p in sorted((data / GRASP).glob("grasp_*.json"))
            if not p.name.endswith(".onnx.json")
        },
        "table": table,
        "zero_shot": _line(summarize_single("HOUSTON zero-shot", zero), []) if zero else None,
        "curve": curve,
    }


def _rate(line: dict[str, Any] | None) -> float | None:
    return None if line is None else line["successes"] / line["total"]


def _rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """A lab's Table I rows over both directions, the zero-shot line first (keyed `ZERO_SHOT`);
    per direction they are in the run's own report."""
    zero = summary.get("zero_shot")
    rows = [zero | {"key": [ZERO_SHOT, None, 1]}] if zero else []
    return rows + [line for line in summary["table"] if line["key"][1] is None]


def _cell(line: dict[str, Any] | None, ci: bool = True) -> str:
    if line is None:
        return "-"
    pct = 100 * line["successes"] / line["total"]
    interval = f", {100 * line['low']:.0f}-{100 * line['high']:.0f}" if ci else ""
    return f"{line['successes']}/{line['total']} ({pct:.1f}%{interval})"


def _pxy(line: dict[str, Any]) -> str:
    return "/".join(str(line["failures"].get(m, 0)) for m in FAILURE_MODES)


def _pybullet_lines(folder: Path | None) -> list[dict[str, Any]]:
    if folder is None:
        return []
    return list(json.loads((folder / REPORT_RESULTS).read_text()).get("table_one", []))


def lab_targets(summary: dict[str, Any], beside: dict[str, Any] | None) -> list[tuple[str, str, bool]]:
    """(target, measured, met) of each target the summary can be held to."""
    found = []
    houston = _both_ways(summary["table"], "houston")
    no_sim = _both_ways(summary["table"], "no_sim_data")
    if houston is not None:
        rate = _rate(houston) or 0.0
        found.append(
            (
                f"HOUSTON fine-tuned on {summary['name']} >= {100 * HOUSTON_RATE_TARGET:.0f}%",
                _cell(houston, ci=False),
                rate >= HOUSTON_RATE_TARGET,
            )
        )
        if no_sim is not None:
            found.append(
                (
                    "HOUSTON above No-Sim-Data (the paper's ordering)",
                    f"{100 * rate:.1f}% against {100 * (_rate(no_sim) or 0):.1f}%",
                    rate > (_rate(no_sim) or 0.0),
                )
            )
        theirs = _both_ways(beside["table"], "houston") if beside else None
        if beside is not None and theirs is not None:
            points = 100 * abs(rate - (_rate(theirs) or 0.0))
            found.append(
                (
                    f"{summary['name']} within {BESIDE_POINTS:.0f} points of {beside['name']} (HOUSTON)",
                    f"{100 * rate:.1f}% against {100 * (_rate(theirs) or 0):.1f}%: {points:.1f} points",
                    points <= BESIDE_POINTS,
                )
            )
    curve = {c["labels"]: c["line"] for c in summary["curve"]}
    full = summary["config"]["labels"]
    if FEW_LABELS in curve and full in curve:
        points = 100 * ((_rate(curve[full]) or 0.0) - (_rate(curve[FEW_LABELS]) or 0.0))
        found.append(
            (
                f"with {FEW_LABELS} labels HOUSTON within {FEW_LABELS_POINTS:.0f} points of its "
                f"{full}-label figure",
                f"{_cell(curve[FEW_LABELS], ci=False)} against {_cell(curve[full], ci=False)}",
                points <= FEW_LABELS_POINTS,
            )
        )
    found.append(
        (
            f"the workflow's machine time <= {WORKFLOW_MIN_TARGET / 60:.0f} h",
            f"{summary['workflow_min']:.0f} min",
            summary["workflow_min"] <= WORKFLOW_MIN_TARGET,
        )
    )
    if summary["operator_min"] is not None:
        found.append(
            (
                f"operator <= {OPERATOR_MIN_TARGET:.0f} min at {OPERATOR_S_PER_ACTION:.0f} s an action",
                f"{summary['labels']['actions']} actions: {summary['operator_min']:.0f} min",
                summary["operator_min"] <= OPERATOR_MIN_TARGET,
            )
        )
    return found


def lab_markdown(
    summary: dict[str, Any], pybullet: list[dict[str, Any]], beside: dict[str, Any] | None
) -> str:
    """OUT/README.md: the workflow's steps, Table I on the lab beside the others, the curve, the targets."""
    name, cfg = summary["name"], summary["config"]
    text = [
        f"# {name}: the lab workflow on a bench it was never trained on",
        "",
        f"{name} is the ray caster's look {summary['look']} (`--renderer raycast --look "
        f"{summary['look']}`), a lab bench stand-in: nothing in the shipped weights has seen it. "
        f"Produced by `houston lab` (the report written at {summary['commit']}; each step's commit "
        "below). The scripted operator labels what the simulator's truth shows (it brushes every "
        "differing pixel); a person's labels would be rougher.",
        "",
        "## The workflow",
        "",
        "| step | command | commit | wall min | what it said |",
        "|---|---|---|---|---|",
    ]
    for s in summary["steps"]:
        said = " / ".join(s["said"][-2:]).replace("|", "/")
        outcomes, runs = s["sessions"], ""
        if len(outcomes) > 1:
            runs = f" ({len(outcomes)} sessions" + "".join(f", {o}" for o in outcomes if o != DONE) + ")"
        commits = ", ".join(c[:7] for c in s["commits"])
        text.append(f"| {s['name']} | `{s['command']}` | {commits} | {s['wall_min']:.1f}{runs} | {said} |")
    grasp = ", ".join(f"{k} {v:.3f}" for k, v in summary["grasp"].items() if v is not None)
    text += [
        "",
        f"The machine's part (snapshots to grasp policies, steps side by side counted once): "
        f"{summary['workflow_min']:.0f} min; "
        + (
            f"the label curve's fine-tunes {summary['curve_min']:.0f} min (beside it at times); "
            if summary["curve"]
            else ""
        )
        + f"the evaluations {summary['evaluation_min']:.0f} min. "
        f"Labels: {summary['labels'] and _tally_line(summary['labels'])}. Held-out in-gripper IoU on the "
        f"lab's own images: {_num(summary['iou_before'])} before fine-tuning, {_num(summary['iou'])} after; "
        f"No-Sim-Data {_num(summary['iou_no_sim'])}. Grasp policies' held-out accuracy: {grasp or '-'}.",
        "",
        f"## Table I on {name}",
        "",
    ]
    others = [(beside["name"], _rows(beside))] if beside else []
    header = f"| line | {name}: successes (%, 95% CI) | P/X/Y |"
    header += "".join(f" {other} |" for other, _ in others) + (" pybullet |" if pybullet else "") + " paper |"
    text += [header, "|---" * (header.count("|") - 1) + "|"]
    for line in _rows(summary):
        method = line["key"][0]
        label = ZERO_SHOT_LABEL if method == ZERO_SHOT else METHOD_LABELS.get(method, method)
        cells = [f"| {label} | {_cell(line)} | {_pxy(line)} |"]
        cells += [f" {_cell(_both_ways(table, method))} |" for _, table in others]
        if pybullet:
            cells.append(f" {_cell(_both_ways(pybullet, method), ci=False)} |")
        paper = PAPER_TABLE_ONE.get((method, None, 1))
        cells.append(f" {paper.successes}/{paper.total} ({100 * paper.rate:.1f}%) |" if paper else " - |")
        text.append("".join(cells))
    text += [
        "",
        "P / X / Y: the failure modes as the paper defines them (`houston.server.eval.failure_mode`). "
        "The zero-shot line runs the shipped segmentation and grasp policies; every other line the "
        "lab's own. Per direction, completion times and plots: `report.md` here (the zero-shot and "
        "curve runs' reports below it); the trials' recordings stay in the data folder's `runs/`.",
        "",
    ]
    if summary["curve"]:
        text += [
            "## HOUSTON against the number of labels",
            "",
            "| labels | HOUSTON, one pass | held-out IoU of the fine-tuned network |",
            "|---|---|---|",
            *(f"| {c['labels']} | {_cell(c['line'])} | {_num(c['iou'])} |" for c in summary["curve"]),
            "",
            f"Each point fine-tunes the shipped network on the first N labelled pairs for the same "
            f"{cfg['label_passes']} pairs seen ({cfg['label_passes']}/N epochs), with the lab's grasp "
            "policies; "
            f"0 is the shipped network; {cfg['labels']} is Table I's HOUSTON line's first pass.",
            "",
        ]
    text += ["## Targets", "", "| target | measured | |", "|---|---|---|"]
    text += [f"| {t} | {m} | {'met' if ok else 'missed'} |" for t, m, ok in lab_targets(summary, beside)]
    return "\n".join([*text, ""])


def _num(value: float | None) -> str:
    return "-" if value is None else f"{value:.3f}"


def _tally_line(tally: dict[str, int]) -> str:
    pairs = tally["accepted"] + tally["rejected"]
    return (
        f"{tally['accepted']} accepted ({tally['corrected']} corrected), {tally['rejected']} rejected; "
        f"{tally['actions']} operator actions, {tally['actions'] / max(pairs, 1):.2f} per image"
    )


def _copy_run(src: Path, dst: Path, plots: bool = False) -> None:
    if not (src / RESULTS).exists():
        return
    dst.mkdir(parents=True, exist_ok=True)
    for name in _RUN_FILES:
        if (src / name).is_file():
            shutil.copy2(src / name, dst / name)
    for png in src.glob("*.png") if plots else ():
        shutil.copy2(png, dst / png.name)


def write_lab_report(
    cfg: LabConfig,
    data: Path,
    journal: LabJournal,
    out: Path,
    pybullet: Path | None = None,
    beside: Path | None = None,
) -> Path:
    """Write OUT/lab_summary.json, OUT/README.md, the runs' reports (Table I's at OUT, the zero-shot's
    and the curve's below it) and the lab's segmentation weights with the grasp policies'
    manifests (OUT/weights); the README's path."""
    data, out = Path(data), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    summary = lab_summary(cfg, data, journal)
    other = json.loads((beside / LAB_REPORT).read_text()) if beside is not None else None
    _copy_run(data / RUNS / TABLE_RUN, out, plots=True)
    _copy_run(data / RUNS / ZERO_SHOT_RUN, out / ZERO_SHOT_RUN)
    for n in (0, *cfg.curve) if cfg.curve else ():
        _copy_run(data / RUNS / curve_run(n), out / "curve" / str(n))
    weights = out / "weights"
    (weights / GRASP).mkdir(parents=True, exist_ok=True)
    for pt in (cfg.segmentation_weights(cfg.labels), cfg.no_sim_weights):
        for suffix in (".pt", ".json", ".onnx", ".onnx.json"):
            if (src := data / Path(pt).with_suffix(suffix)).is_file():
                shutil.copy2(src, weights / src.name)
    for manifest in (data / GRASP).glob("grasp_*.json"):
        shutil.copy2(manifest, weights / GRASP / manifest.name)
    (out / LAB_REPORT).write_text(json.dumps(summary, indent=1) + "\n")
    readme = out / "README.md"
    readme.write_text(lab_markdown(summary, _pybullet_lines(pybullet), other))
    return readme
