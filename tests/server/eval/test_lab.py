"""`houston lab`: the workflow's commands are real `houston` commands, steps run in order and
side by side, resume after a failure or a kill, a data folder holds one lab; the lab report's
times, curve and targets."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from houston.core.errors import ConfigError, HoustonError
from houston.server.cli import parse
from houston.server.eval.lab import JOURNAL, LabConfig, LabJournal, Step, lab_stages, run_lab
from houston.server.eval.report.lab import (
    _busy_minutes,
    lab_markdown,
    lab_summary,
    lab_targets,
    write_lab_report,
)

LAB_B = LabConfig(look=23, name="labB", methods=("houston", "no_sim_data"), trials=1, curve=())
QUICK = LabConfig(look=5, name="quick", labels=4, curve=(2,), demos=1, configs=(0,))


def _names(cfg: LabConfig) -> list[list[str]]:
    return [[step.name for step in stage] for stage in lab_stages(cfg)]


def test_the_stages_follow_the_recipe_and_what_the_methods_need():
    full = _names(LabConfig())
    assert full[0] == ["snapshots"]
    assert full[1] == ["labels", "labels_25", "labels_50", "labels_100"]
    assert full[2] == ["finetune_200"]
    assert full[3] == ["no_sim", "demos_PSM1", "demos_PSM2"]  # side by side
    assert full[4:7] == [[f"grasp_{a}_{x}" for a in ("PSM1", "PSM2")] for x in ("x", "y", "xy")]
    assert [s[0] for s in full[-6:]] == [
        "eval_tableI",
        "eval_zeroshot",
        "eval_curve_0",
        "eval_curve_25",
        "eval_curve_50",
        "eval_curve_100",
    ]
    lab_b = [name for stage in _names(LAB_B) for name in stage]
    assert "grasp_PSM1_xy" not in lab_b and "no_sim" in lab_b  # no Shared line, no curve
    assert not any(name.startswith(("labels_", "eval_curve")) for name in lab_b)
    fewer = LabConfig(methods=("houston",), curve=())
    assert "no_sim" not in [name for stage in _names(fewer) for name in stage]


@pytest.mark.parametrize("cfg", [LabConfig(), LAB_B, QUICK], ids=["labA", "labB", "quick"])
def test_every_step_is_a_houston_command_that_parses(cfg, tmp_path, monkeypatch):
    """Each step's arguments parse as `houston` parses them (names, values, the folders and
    weights they read laid out as the earlier steps leave them)."""
    monkeypatch.chdir(tmp_path)
    for folder in ("snaps", "labels", "demos/PSM1", "demos/PSM2", "grasp", "runs", "w"):
        (tmp_path / folder).mkdir(parents=True)
    for n in cfg.curve:
        (tmp_path / f"pairs_{n}").mkdir()
        (tmp_path / f"labels_{n}").mkdir()
    for n in (cfg.labels, *cfg.curve):
        (tmp_path / cfg.segmentation_weights(n)).touch()
    (tmp_path / cfg.no_sim_weights).touch()
    for stage in lab_stages(cfg):
        for step in stage:
            command = parse(list(step.argv))
            assert type(command).__name__, step.command
            if step.argv[0] in ("snapshot", "collect", "eval"):
                look = getattr(command, "look", None) or command.plan.look
                assert (look.renderer, look.seed) == ("raycast", cfg.look), step.command


def test_bad_lab_options_are_refused_with_the_option_named():
    with pytest.raises(ConfigError, match="--curve"):
        LabConfig(labels=50, curve=(25, 50))
    with pytest.raises(ConfigError, match="--methods"):
        LabConfig(methods=("no_sim_data", "houston"))
    with pytest.raises(ConfigError, match="--name"):
        LabConfig(name="lab A")
    with pytest.raises(ConfigError, match="--labels"):
        LabConfig(labels=1, curve=())


# A stand-in for `houston`: prints its closing line, writes what a training command writes (its
# --out with .json and .onnx beside it), and fails where FAIL names its subcommand words.
FAKE = textwrap.dedent(
    """
    import os, sys, time
    from pathlib import Path
    words = " ".join(a for a in sys.argv[1:3])
    with open("calls.txt", "a") as f:
        f.write(" ".join(sys.argv[1:]) + "\\n")
    if os.environ.get("FAIL") == words and not Path("fixed").exists():
        print("houston: error: the fake step failed", file=sys.stderr)
        sys.exit(2)
    if sys.argv[1] == "snapshot":
        for k in range(int(sys.argv[sys.argv.index("--count") + 1])):
            Path(sys.argv[sys.argv.index("--out") + 1], f"pair_{k:04d}").mkdir(parents=True, exist_ok=True)
    if "--out" in sys.argv and sys.argv[1] == "train":
        out = sys.argv[sys.argv.index("--out") + 1]
        if out.endswith(".pt"):
            for suffix in (".pt", ".json", ".onnx"):
                Path(out).parent.mkdir(parents=True, exist_ok=True)
                Path(out).with_suffix(suffix).write_text("{}")
        else:
            name = sys.argv[sys.argv.index("--only") + 1]
            for suffix in (".pt", ".json", ".onnx"):
                Path(out).mkdir(exist_ok=True)
                (Path(out) / f"grasp_{name}").with_suffix(suffix).write_text("{}")
    time.sleep(60 if os.environ.get("SLOW") == words else 0.05)
    print("working")
    print(f"finished {words}")
    """
)


def _program(tmp_path: Path) -> tuple[str, ...]:
    script = tmp_path / "fake_houston.py"
    script.write_text(FAKE)
    return (sys.executable, str(script))


def _calls(data: Path) -> list[str]:
    path = data / "calls.txt"
    return path.read_text().splitlines() if path.exists() else []


@pytest.mark.slow
def test_the_workflow_runs_every_step_once_and_a_second_run_runs_nothing(tmp_path):
    data, said = tmp_path / "lab", []
    journal = run_lab(QUICK, data, _program(tmp_path), said.append)
    every = [step for stage in lab_stages(QUICK) for step in stage]
    calls = _calls(data)
    assert sorted(calls) == sorted(" ".join(step.argv) for step in every)
    stage_of = {" ".join(step.argv): k for k, stage in enumerate(lab_stages(QUICK)) for step in stage}
    assert [stage_of[c] for c in calls] == sorted(stage_of[c] for c in calls)  # stage after stage
    assert set(journal.steps) == {step.name for step in every}
    assert journal.steps["snapshots"][0]["said"] == ["working", "finished snapshot --stereo"]
    assert (data / "logs" / "snapshots.out").is_file()
    assert sorted(p.name for p in (data / "pairs_2").iterdir()) == ["pair_0000", "pair_0001"]
    assert (data / "pairs_2" / "pair_0001").resolve() == (data / "snaps" / "pair_0001").resolve()
    run_lab(QUICK, data, _program(tmp_path), said.append)
    assert len(_calls(data)) == len(every)  # all done: journalled or their outputs there
    assert any("done (journalled" in line for line in said) and any("there)" in line for line in said)


@pytest.mark.slow
def test_a_failed_step_says_which_and_the_next_run_goes_on_from_it(tmp_path, monkeypatch):
    data = tmp_path / "lab"
    monkeypatch.setenv("FAIL", "collect --out")
    with pytest.raises(HoustonError, match=r"demos_PSM1 \(exit 2: houston: error: the fake step failed\)"):
        run_lab(QUICK, data, _program(tmp_path), lambda _: None)
    ran = _calls(data)
    assert not any(call.startswith("train grasp") for call in ran)  # the stage after never started
    assert "no_sim" in json.loads((data / JOURNAL).read_text())["steps"]  # its sibling finished
    (data / "fixed").touch()
    run_lab(QUICK, data, _program(tmp_path), lambda _: None)
    again = _calls(data)[len(ran) :]
    assert sorted(call.split()[2] for call in again[:2]) == ["demos/PSM1", "demos/PSM2"]
    assert not any(call.startswith(("snapshot", "label")) or "--no-sim" in call for call in again)
    assert sum("--data labels " in call for call in again) == 0  # the fine-tune on all labels: done


def test_an_interrupt_stops_the_steps_and_journals_them_interrupted(tmp_path):
    data = tmp_path / "lab"
    script = tmp_path / "lab_run.py"
    script.write_text(
        "from houston.server.eval.lab import LabConfig, run_lab\n"
        f"cfg = LabConfig(look=5, name='quick', labels=4, curve=())\n"
        f"run_lab(cfg, {str(data)!r}, {_program(tmp_path)!r})\n"
    )
    lab = subprocess.Popen([sys.executable, str(script)], env=os.environ | {"SLOW": "snapshot --stereo"})
    journal = data / "logs" / "snapshots.out"
    deadline = time.monotonic() + 60
    while not (data / "calls.txt").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    lab.send_signal(signal.SIGINT)
    assert lab.wait(timeout=60) != 0
    sessions = json.loads((data / JOURNAL).read_text())["steps"]["snapshots"]
    assert [s["outcome"] for s in sessions] == ["interrupted"]
    assert "finished" not in journal.read_text()  # the step was stopped, not left to run on
    assert _calls(data) == [
        " ".join(lab_stages(LabConfig(look=5, name="quick", labels=4, curve=()))[0][0].argv)
    ]


def test_a_data_folder_holds_one_lab(tmp_path):
    LabJournal(tmp_path, QUICK).record(Step("snapshots", ("snapshot",)), 0.0, 1.0, ["ok"])
    with pytest.raises(HoustonError, match="holds lab"):
        LabJournal(tmp_path, LabConfig(look=QUICK.look + 1, name=QUICK.name))
    (tmp_path / JOURNAL).write_text("{not json")
    with pytest.raises(HoustonError, match="not a lab journal"):
        LabJournal(tmp_path, QUICK)


def test_side_by_side_steps_count_once_in_the_workflow_time():
    assert _busy_minutes([(0, 600), (60, 300), (600, 660), (1200, 1260)]) == pytest.approx(12.0)
    assert _busy_minutes([]) == 0.0


def _line(method: str, successes: int, total: int) -> dict:
    return {
        "key": [method, None, 1],
        "label": method,
        "successes": successes,
        "total": total,
        "low": 0.0,
        "high": 1.0,
        "failures": {"P": 1, "X": 2, "Y": total - successes - 3},
    }


def test_the_report_holds_the_lab_to_its_targets(tmp_path):
    cfg = LabConfig(curve=(50,))
    journal = LabJournal(tmp_path, cfg)
    journal.record(Step("snapshots", ("snapshot",)), 0.0, 600.0, ["wrote 200"])
    journal.record(Step("finetune_50", ("train",)), 0.0, 6000.0, ["wrote"])  # the curve's: not counted
    summary = lab_summary(cfg, tmp_path, journal)
    assert summary["workflow_min"] == pytest.approx(10.0) and summary["curve_min"] == pytest.approx(100.0)
    summary |= {
        "table": [_line("houston", 203, 224), _line("no_sim_data", 50, 56)],
        "curve": [
            {"labels": 50, "iou": 0.7, "line": _line("houston", 50, 56)},
            {"labels": 200, "iou": 0.75, "line": _line("houston", 52, 56)},
        ],
        "labels": {"accepted": 200, "rejected": 0, "actions": 500, "corrected": 10},
        "operator_min": 25.0,
    }
    beside = {"name": "labA", "table": [_line("houston", 195, 224)]}  # 87.1%: 3.6 points off
    verdicts = {target.split(" (")[0]: ok for target, _, ok in lab_targets(summary, beside)}
    assert verdicts == {
        "HOUSTON fine-tuned on labA >= 90%": True,  # 203/224 = 90.6%
        "HOUSTON above No-Sim-Data": True,  # 90.6% against 50/56 = 89.3%
        "labA within 5 points of labA": True,
        "with 50 labels HOUSTON within 3 points of its 200-label figure": False,  # 3.6 points
        "the workflow's machine time <= 2 h": True,
        "operator <= 30 min at 3 s an action": True,
    }
    text = lab_markdown(summary, [_line("houston", 190, 224)], beside)
    row = "| HOUSTON | 203/224 (90.6%, 0-100) | 1/2/18 | 195/224 (87.1%, 0-100) | 190/224 (84.8%) |"
    assert row + " 216/224 (96.4%) |" in text  # the lab, the other lab, pybullet, the paper
    assert "| with 50 labels HOUSTON within 3 points of its 200-label figure |" in text


@pytest.mark.slow
def test_the_report_is_written_from_a_journal_alone(tmp_path):
    data, out = tmp_path / "lab", tmp_path / "out"
    journal = run_lab(QUICK, data, _program(tmp_path), lambda _: None)
    readme = write_lab_report(QUICK, data, journal, out)
    text = readme.read_text()
    assert "| snapshots | `houston snapshot --stereo --count 4 --renderer raycast --look 5" in text
    summary = json.loads((out / "lab_summary.json").read_text())
    assert summary["table"] == [] and summary["name"] == "quick"
    assert (out / "weights" / "segnet_quick_4.onnx").is_file()
