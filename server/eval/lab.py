"""The lab workflow as one resumable command (`houston lab`): on a lab bench stand-in (a fixed
look of the ray caster) the stereo snapshots, their masks labelled by the scripted operator, the
segmentation fine-tuned from the shipped weights and No-Sim-Data trained on the labels alone,
grasp demonstrations per receiving arm, the grasp policies, then Table I's lines, the zero-shot
line and the label curve (`houston.server.eval.report.lab` writes their report).

Each step is a `houston` command, what a lab would type, run in its own process in the data
folder with its output logged (DATA/logs/STEP.out, .err); steps that share no input run side by
side, one stage at a time. A step whose outputs are all there, or whose very command finished
before, is not run again; every step is a command that resumes itself, so the same `houston lab`
after a kill goes on where it stopped, and a changed one (more methods, more trials) adds what it
asks for. DATA/lab.json journals each step's sessions (done, failed or interrupted).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from houston.control.grasp_train_config import ensemble_jobs
from houston.control.methods import MethodName
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError, HoustonError, Interrupted
from houston.core.provenance import source_commit
from houston.core.records import write_atomically
from houston.perception.segnet import DEFAULT_WEIGHTS, shipped_weights
from houston.sim.look import LAB_A

__all__ = [
    "DONE",
    "GRASP",
    "JOURNAL",
    "LABELS",
    "LAB_METHODS",
    "RUNS",
    "TABLE_RUN",
    "ZERO_SHOT_RUN",
    "LabConfig",
    "LabJournal",
    "Step",
    "curve_run",
    "lab_stages",
    "run_lab",
]

JOURNAL = "lab.json"
Say = Callable[[str], None]  # where the workflow's progress lines go
LOGS = "logs"
# Table I's lines on a lab bench, HOUSTON first (the label curve and the targets read its line).
LAB_METHODS: tuple[MethodName, ...] = (
    "houston",
    "houston_verified",
    "no_sim_data",
    "shared_xy",
    "open_loop",
    "depth_based",
)
# The data folder's layout, relative to DATA (what the commands are given, so the eval runs'
# recorded weights read the same after DATA moves).
SNAPSHOTS, LABELS, WEIGHTS, DEMOS, GRASP, RUNS = "snaps", "labels", "w", "demos", "grasp", "runs"
TABLE_RUN, ZERO_SHOT_RUN = "tableI", "zeroshot"
_NAME = re.compile(r"[A-Za-z0-9_-]{1,40}")
# How long a step given SIGINT has to stop before it is killed, and how often steps side by
# side are looked at, s.
_STOP_GRACE_S = 30.0
_POLL_S = 0.2
DONE = "done"  # a journalled session's outcome when its command exited 0


@dataclass(frozen=True)
class LabConfig:
    """One lab's workflow: its look, how many labels and demonstrations, the label curve, the
    methods and trial counts of its Table I, the seeds and the training lengths."""

    look: int = LAB_A.seed
    """seed of the ray caster's look the bench is drawn in, an integer >= 0 (lab A 11, lab B 23)"""
    name: str = "labA"
    """the lab's name in its weights' file names and the report: 1-40 letters, digits, - or _"""
    labels: int = 200
    """stereo snapshots to take and label, >= 2 (the paper: 200)"""
    curve: tuple[int, ...] = (25, 50, 100)
    """the label curve: label counts below --labels, each fine-tuned on and HOUSTON run once; empty: none"""
    methods: tuple[MethodName, ...] = LAB_METHODS
    """Table I's methods on the lab bench, HOUSTON first"""
    trials: int | None = None
    """passes over the 28 configurations for every method of Table I, >= 1; none: the paper's counts"""
    configs: tuple[int, ...] | None = None
    """configuration ids of every evaluation, each 0..27 (a quick try); none: all 28"""
    zero_shot: bool = True
    """also run HOUSTON with the shipped weights alone on the lab (one pass)"""
    demos: int = 200
    """grasp demonstrations per receiving arm, >= 1"""
    workers: int = 2
    """simulators of each evaluation, >= 1"""
    snapshot_seed: int = 1000
    """seed of the first snapshot's scene, an integer >= 0"""
    collect_seed: int = 15
    """seed of the demonstrations' scenes, an integer >= 0"""
    eval_seed: int = 0
    """base seed of the evaluations, an integer >= 0"""
    label_passes: int = 4000
    """fine-tuning length as labelled pairs seen: epochs = this / labels (20 at 200), >= 1"""
    no_sim_epochs: int = 40
    """epochs of No-Sim-Data's training on the labels alone, >= 1"""
    grasp_epochs: int = 5
    """epochs per grasp-policy ensemble member, >= 1"""

    def __post_init__(self) -> None:
        if self.look < 0:
            raise ConfigError(f"--look must be >= 0, got {self.look}")
        if not _NAME.fullmatch(self.name):
            raise ConfigError(f"--name must be 1-40 letters, digits, - or _, got {self.name!r}")
        for option, value, low in (
            ("labels", self.labels, 2),
            ("demos", self.demos, 1),
            ("workers", self.workers, 1),
            ("snapshot-seed", self.snapshot_seed, 0),
            ("collect-seed", self.collect_seed, 0),
            ("eval-seed", self.eval_seed, 0),
            ("label-passes", self.label_passes, 1),
            ("no-sim-epochs", self.no_sim_epochs, 1),
            ("grasp-epochs", self.grasp_epochs, 1),
        ):
            if value < low:
                raise ConfigError(f"--{option} must be >= {low}, got {value}")
        if self.trials is not None and self.trials < 1:
            raise ConfigError(f"--trials must be >= 1, got {self.trials}")
        if bad := [n for n in self.curve if not 1 <= n < self.labels]:
            raise ConfigError(f"--curve: label counts must be within 1..{self.labels - 1}, got {bad}")
        if not self.methods or self.methods[0] != "houston":
            raise ConfigError("--methods must start with houston (the curve and the targets read its line)")

    @property
    def look_args(self) -> tuple[str, ...]:
        return ("--renderer", LAB_A.renderer, "--look", str(self.look))

    def segmentation_weights(self, labels: int) -> str:
        """DATA-relative path of the segmentation fine-tuned on the first `labels` labels."""
        return f"{WEIGHTS}/segnet_{self.name}_{labels}.pt"

    @property
    def no_sim_weights(self) -> str:
        return f"{WEIGHTS}/segnet_nosim_{self.name}_{self.labels}.pt"

    def finetune_epochs(self, labels: int) -> int:
        return max(1, round(self.label_passes / labels))


@dataclass(frozen=True)
class Step:
    """One command of the workflow: its journal name, the `houston` arguments, and the files
    (DATA-relative) whose presence means it is done; none: it resumes itself, so it always runs."""

    name: str
    argv: tuple[str, ...]
    outputs: tuple[str, ...] = ()

    @property
    def command(self) -> str:
        return "houston " + " ".join(self.argv)

    def done(self, data: Path) -> bool:
        return bool(self.outputs) and all((data / p).is_file() for p in self.outputs)


def _written(weights: str) -> tuple[str, ...]:
    """What a training command writes for `weights` (.pt), its ONNX export last."""
    return tuple(str(Path(weights).with_suffix(suffix)) for suffix in (".pt", ".json", ".onnx"))


def _labels_folder(labels: int, cfg: LabConfig) -> str:
    return LABELS if labels == cfg.labels else f"{LABELS}_{labels}"


def _pairs_folder(labels: int, cfg: LabConfig) -> str:
    return SNAPSHOTS if labels == cfg.labels else f"pairs_{labels}"


def _words(*parts: str | int | Path | Sequence[str]) -> tuple[str, ...]:
    """A command's arguments: a str split at spaces (option names, DATA-relative paths), an int
    as its digits, a Path or a sequence's items whole."""
    words: list[str] = []
    for part in parts:
        if isinstance(part, str):
            words += part.split()
        elif isinstance(part, int | Path):
            words.append(str(part))
        else:
            words += list(part)
    return tuple(words)


def _finetune(cfg: LabConfig, labels: int) -> Step:
    out = cfg.segmentation_weights(labels)
    argv = _words(
        "train segmentation --from", shipped_weights(DEFAULT_WEIGHTS), "--data", _labels_folder(labels, cfg),
        "--out", out, "--finetune-epochs", cfg.finetune_epochs(labels),
    )  # fmt: skip
    return Step(f"finetune_{labels}", argv, _written(out))


def _eval(cfg: LabConfig, run: str, methods: Sequence[str], trials: int | None, *weights: str) -> Step:
    argv = _words(
        f"eval single --out {RUNS}/{run} --methods", methods, cfg.look_args,
        "--workers", cfg.workers, "--seed", cfg.eval_seed, weights,
    )  # fmt: skip
    if trials is not None:
        argv += _words("--trials", trials)
    if cfg.configs is not None:
        argv += _words("--configs", [str(c) for c in cfg.configs])
    return Step(f"eval_{run}", argv)


def _grasp(cfg: LabConfig, arm: str, axis: str) -> Step:
    argv = _words(
        f"train grasp --data {DEMOS}/{arm} --out {GRASP} --only {arm}_{axis}",
        "--grasp-epochs", cfg.grasp_epochs, "--threads 1",
    )  # fmt: skip
    return Step(f"grasp_{arm}_{axis}", argv, _written(f"{GRASP}/grasp_{arm}_{axis}.pt"))


def curve_run(labels: int) -> str:
    """The run folder (under DATA/runs) of the label curve's point at `labels` labels."""
    return f"curve_{labels}"


def lab_stages(cfg: LabConfig) -> list[tuple[Step, ...]]:
    """The workflow in order, each stage's steps run side by side."""
    snapshots = Step(
        "snapshots",
        _words(
            "snapshot --stereo --count",
            cfg.labels,
            cfg.look_args,
            "--out",
            SNAPSHOTS,
            "--seed",
            cfg.snapshot_seed,
        ),
    )
    labels = tuple(
        Step(
            "labels" if n == cfg.labels else f"labels_{n}",
            _words(
                "label masks --pairs", _pairs_folder(n, cfg), "--out", _labels_folder(n, cfg), "--scripted"
            ),
        )
        for n in (cfg.labels, *cfg.curve)
    )
    no_sim = Step(
        "no_sim",
        _words(
            f"train segmentation --data {LABELS} --no-sim --out", cfg.no_sim_weights,
            "--finetune-epochs", cfg.no_sim_epochs, "--threads 1",
        ),
        _written(cfg.no_sim_weights),
    )  # fmt: skip
    collect_args = _words(
        "--demos", cfg.demos, "--seed", cfg.collect_seed, cfg.look_args,
        "--segmentation", cfg.segmentation_weights(cfg.labels),
    )  # fmt: skip
    collect = tuple(
        Step(f"demos_{arm}", _words(f"collect --out {DEMOS}/{arm} --arms {arm}", collect_args))
        for arm in ARM_NAMES
    )
    jobs = ensemble_jobs("shared_xy" in cfg.methods)
    grasp_stages = [  # one ensemble per arm side by side, axis by axis
        tuple(_grasp(cfg, arm, axis) for arm, job_axis in jobs if job_axis == axis)
        for axis in dict.fromkeys(axis for _, axis in jobs)
    ]
    stages: list[tuple[Step, ...]] = [(snapshots,), labels, (_finetune(cfg, cfg.labels),)]
    stages.append(((no_sim,) if "no_sim_data" in cfg.methods else ()) + collect)
    stages += grasp_stages
    stages += [(_finetune(cfg, n),) for n in cfg.curve]
    lab_weights: tuple[str, ...] = ("--grasp", GRASP, "--segmentation", cfg.segmentation_weights(cfg.labels))
    if "no_sim_data" in cfg.methods:
        lab_weights += ("--segmentation-no-sim", cfg.no_sim_weights)
    stages.append((_eval(cfg, TABLE_RUN, cfg.methods, cfg.trials, *lab_weights),))
    if cfg.zero_shot:
        stages.append((_eval(cfg, ZERO_SHOT_RUN, ["houston"], 1, "--record", "none"),))
    if cfg.curve:
        stages.append((_eval(cfg, curve_run(0), ["houston"], 1, "--grasp", GRASP),))
        for n in cfg.curve:
            weights = ("--grasp", GRASP, "--segmentation", cfg.segmentation_weights(n))
            stages.append((_eval(cfg, curve_run(n), ["houston"], 1, *weights),))
    return stages


def link_curve_pairs(cfg: LabConfig, data: Path) -> None:
    """DATA/pairs_N for each curve count N: links to the first N snapshot folders, in order."""
    snapshots = data / SNAPSHOTS
    folders = sorted(p.name for p in snapshots.iterdir() if p.is_dir()) if snapshots.is_dir() else []
    if len(folders) < max(cfg.curve, default=0):
        raise HoustonError(
            f"lab: {snapshots} holds {len(folders)} snapshots; the label curve needs {max(cfg.curve)}"
        )
    for n in cfg.curve:
        pairs = data / _pairs_folder(n, cfg)
        pairs.mkdir(exist_ok=True)
        for name in folders[:n]:
            link = pairs / name
            if not link.exists():
                link.symlink_to(Path("..") / SNAPSHOTS / name, target_is_directory=True)


class LabJournal:
    """DATA/lab.json: the lab's look and name (a data folder holds one lab), and per step the
    sessions that ran it, each with its command, start and end (s since the epoch), closing lines
    (a failure's: its last error), outcome and the commit it ran at; written whole, atomically."""

    def __init__(self, data: Path, cfg: LabConfig) -> None:
        self.path = Path(data) / JOURNAL
        identity = {"name": cfg.name, "look": cfg.look}
        self.doc: dict[str, Any] = {"lab": identity, "steps": {}}
        if self.path.exists():
            try:
                self.doc = json.loads(self.path.read_text())
            except (OSError, json.JSONDecodeError) as exc:
                raise HoustonError(
                    f"{self.path} is not a lab journal ({exc}); move it away to start afresh"
                ) from exc
            if self.doc.get("lab") != identity:
                raise HoustonError(
                    f"--data {data} holds lab {self.doc.get('lab')}, not {identity}; give another folder"
                )

    @property
    def steps(self) -> dict[str, list[dict[str, Any]]]:
        """Per step name its sessions, in order."""
        return self.doc["steps"]

    def finished(self, step: Step) -> bool:
        """Whether a session of this very command finished (a changed command runs again)."""
        return any(
            s["command"] == step.command and s.get("outcome", DONE) == DONE
            for s in self.steps.get(step.name, [])
        )

    def record(self, step: Step, started: float, ended: float, said: list[str], outcome: str = DONE) -> None:
        """Journal one session of `step`: `outcome` DONE, "exit N" or "interrupted"."""
        session = {"command": step.command, "started": started, "ended": ended, "said": said}
        session |= {"outcome": outcome, "commit": source_commit(short=True)}
        self.steps.setdefault(step.name, []).append(session)
        write_atomically(self.path, json.dumps(self.doc, indent=1))


def _last_lines(path: Path, keep: int) -> list[str]:
    """The last `keep` non-empty lines of a step's log (stdout: its results; stderr: its error)."""
    lines = [line.strip() for line in path.read_text(errors="replace").splitlines() if line.strip()]
    return lines[-keep:]


def _stop(procs: Sequence[subprocess.Popen[bytes]]) -> None:
    """SIGINT to every running step's process group, then SIGKILL to any still running."""
    for p in procs:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGINT)
    deadline = time.monotonic() + _STOP_GRACE_S
    for p in procs:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def _run_stage(
    steps: Sequence[Step], data: Path, journal: LabJournal, program: Sequence[str], say: Say
) -> None:
    """Start the stage's steps side by side and journal each as it ends; a step that failed is
    named with its last error line once its siblings are done; an interrupt stops them all."""
    logs = data / LOGS
    logs.mkdir(exist_ok=True)
    running: dict[str, tuple[Step, subprocess.Popen[bytes], float]] = {}
    failed = []
    try:
        for step in steps:
            say(f"lab: {step.name}: {step.command}")
            with open(logs / f"{step.name}.out", "ab") as out, open(logs / f"{step.name}.err", "ab") as err:
                proc = subprocess.Popen(
                    [*program, *step.argv], cwd=data, stdout=out, stderr=err, start_new_session=True
                )
            running[step.name] = (step, proc, time.time())
        while running:
            for name, (step, proc, started) in list(running.items()):
                if proc.poll() is None:
                    continue
                del running[name]
                minutes = (time.time() - started) / 60
                if proc.returncode == 0:
                    said = _last_lines(logs / f"{name}.out", 4)
                    journal.record(step, started, time.time(), said)
                    say(f"lab: {name} done in {minutes:.1f} min: {' / '.join(said[-2:])}")
                else:
                    error = (_last_lines(logs / f"{name}.err", 1) or ["(nothing on stderr)"])[0]
                    journal.record(step, started, time.time(), [error], outcome=f"exit {proc.returncode}")
                    failed.append(f"{name} (exit {proc.returncode}: {error})")
            time.sleep(_POLL_S)
    except (KeyboardInterrupt, Interrupted):
        _stop([proc for _, proc, _ in running.values()])
        for step, _, started in running.values():
            journal.record(step, started, time.time(), [], outcome="interrupted")
        raise Interrupted("stopped by SIGINT; run the same command again to go on") from None
    if failed:
        raise HoustonError(f"lab: step {'; '.join(failed)}; its log is in {logs}; fix it and run again")


def run_lab(
    cfg: LabConfig,
    data: Path,
    program: Sequence[str] = (sys.executable, "-m", "houston.server.cli"),
    say: Say = print,
) -> LabJournal:
    """Run the workflow of `cfg` in the data folder `data` (made if new), each stage's steps
    not yet done side by side; `program` is the `houston` command line. The journal after it."""
    data = Path(data)
    data.mkdir(parents=True, exist_ok=True)
    journal = LabJournal(data, cfg)
    for stage in lab_stages(cfg):
        if stage and stage[0].name.startswith("labels"):
            link_curve_pairs(cfg, data)
        todo = []
        for step in stage:
            if step.done(data):
                say(f"lab: {step.name}: done ({', '.join(step.outputs)} there)")
            elif journal.finished(step):
                say(f"lab: {step.name}: done (journalled in {journal.path.name})")
            else:
                todo.append(step)
        if todo:
            _run_stage(todo, data, journal, program, say)
    return journal
