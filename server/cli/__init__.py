"""The `houston` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import os
import signal
import sys

if os.path.basename(sys.argv[0]) == "houston":
    # Ctrl-C while the modules below load (seconds on a busy machine) ends quietly: nothing runs yet.
    signal.signal(signal.SIGINT, lambda *_: os._exit(130))

import contextlib
import functools
import io
import itertools
import logging
import re
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

import numpy as np
import tyro

from houston.control.methods import METHOD_NAMES
from houston.core.bench import load_bench_config
from houston.core.errors import BusUnavailable, HoustonError, Interrupted
from houston.core.urdf import psm_urdf
from houston.server.bench.cpu_load import MAX_HOGS
from houston.server.bus.keys import key_table_markdown
from houston.server.bus.zenoh_session import DEFAULT_ENDPOINT, client_bus, node_bus
from houston.sim.configurations import N_CONFIGURATIONS, StartConfiguration
from houston.sim.needle import needle_by_id

if TYPE_CHECKING:
    from houston.server.datasets.open_loop_handover import HandoverOutcome
    from houston.sim.world import SimWorld

# Every option's help is one line of its command's docstring (Args section) and gives the
# range or format; the checks below hold each option to it, as one HoustonError line.

ArmName = Literal["PSM1", "PSM2"]

_ENDPOINT = re.compile(r"[a-z][a-z0-9-]*/(?P<host>[^/]+):(?P<port>[0-9]{1,5})")


def _check_threads(threads: int) -> None:
    """HoustonError unless `--threads` is a thread count a session or torch takes."""
    from houston.perception.onnx_session import MAX_THREADS

    if not 1 <= threads <= MAX_THREADS:
        raise HoustonError(f"--threads must be within 1..{MAX_THREADS}, got {threads}")


def _at_least(option: str, value: int, low: int) -> None:
    if value < low:
        raise HoustonError(f"--{option} must be >= {low}, got {value}")


def _hogs(hogs: int) -> None:
    if not 0 <= hogs <= MAX_HOGS:
        raise HoustonError(f"--hogs must be in 0..{MAX_HOGS}, got {hogs}")


def _writable(option: str, path: Path, folder: Path) -> None:
    """`folder`, or the nearest existing one above it where it is still to be made, is a folder
    this process may write in (`path`: the option's value, for the message)."""
    above = next(p for p in (folder, *folder.parents) if p.exists())
    if not above.is_dir():
        raise HoustonError(f"--{option} {path}: {above} is a file, not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise HoustonError(f"--{option} {path}: no permission to write in {above}")


def _output_file(option: str, path: Path, new_folders: bool = False) -> None:
    """A file a command will write: not a folder, in a folder it may write in, which must exist
    unless the command makes it (`new_folders`)."""
    if path.is_dir():
        raise HoustonError(f"--{option} {path} is a folder; name a file")
    if not new_folders and not path.parent.exists():
        raise HoustonError(f"--{option} {path}: the folder {path.parent} does not exist")
    _writable(option, path, path.parent)  # a file where its folder should be, too


def _output_folder(option: str, path: Path) -> None:
    """A folder a command writes into (made if new): not a file, and one it may write in."""
    if path.exists() and not path.is_dir():
        raise HoustonError(f"--{option} {path} is a file; name a folder")
    _writable(option, path, path)


def _input_folder(option: str, path: Path) -> None:
    """A folder a command reads: it must exist (a command that only reads makes none)."""
    if not path.is_dir():
        what = "is a file, not a folder" if path.exists() else "does not exist"
        raise HoustonError(f"--{option} {path} {what}")


# What training and export need beyond the runtime, and how to install it.
TRAINING_MODULES = ("torch", "onnx", "onnxscript")
TRAINING_EXTRA = 'pip install -e ".[train]"'


def _training_extra(command: str) -> None:
    """Check that the `train` extra (torch, onnx, onnxscript) is installed, before `command`
    needs it: without it, one line saying how to install it. Found, not imported: torch's import
    takes seconds, and a command's other options are checked before it."""
    import importlib.util

    missing = []
    for module in TRAINING_MODULES:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(module)
    if missing:
        needed = ", ".join(missing)
        raise HoustonError(f"houston {command} needs {needed} (the train extra): {TRAINING_EXTRA}")


def _positive(option: str, value: float) -> None:
    if not (np.isfinite(value) and value > 0):
        raise HoustonError(f"--{option} must be a positive number, got {value}")


def _endpoint(option: str, value: str) -> None:
    match = _ENDPOINT.fullmatch(value)
    if match is None or not 1 <= int(match["port"]) <= 65535:
        raise HoustonError(f"--{option} must be a zenoh endpoint tcp/HOST:PORT, got {value!r}")


def _scene(config: int = 0, needle: int = 1, seed: int = 0) -> None:
    """Check `--config`, `--needle` and `--seed` before anything is built."""
    StartConfiguration.from_id(config)
    needle_by_id(needle)
    _at_least("seed", seed, 0)


def _world(bench: Path | None, cable_scale: float = 1.0, camera_scale: float = 1.0) -> SimWorld:
    if not (np.isfinite(cable_scale) and cable_scale >= 0):
        raise HoustonError(f"--cable-scale must be a non-negative number, got {cable_scale}")
    if not (np.isfinite(camera_scale) and 0 < camera_scale <= 4):
        raise HoustonError(f"--camera-scale must be in (0, 4], got {camera_scale}")
    from houston.sim.cable_error import CableErrorConfig
    from houston.sim.world import SimOptions, SimWorld

    options = SimOptions(cable=CableErrorConfig().scaled(cable_scale))
    bench_config = load_bench_config(bench)
    if camera_scale != 1.0:
        bench_config = bench_config.with_camera_scale(camera_scale)
    return SimWorld(bench_config, options)


def demo(
    config: int = 0,
    giver: ArmName = "PSM1",
    needle: int = 1,
    seed: int = 0,
    bench: Path | None = None,
) -> None:
    """Run one full HOUSTON handover headless in the simulator (stereo perception, presentation,
    learned grasp correction), print each phase event as it happens and a summary of what it
    did. `houston grid` is the open-loop calibration check.

    Args:
        config: start configuration id, 0..27
        giver: the arm that presents the needle, PSM1 or PSM2
        needle: needle id, 1..4 (1: the training needle)
        seed: random seed, an integer >= 0
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from collections.abc import Mapping as MappingType

    from houston.control.handover import HandoverEvent
    from houston.control.methods import METHODS
    from houston.control.needle_observer import Observer
    from houston.core.bench import other_arm
    from houston.core.interfaces import Camera
    from houston.server.eval.trial import run_trial
    from houston.server.recordings.writer import TrialRecorder

    method = "houston"
    side = {"PSM1": "left", "PSM2": "right"}
    doing = {
        "acquire": "looks for the needle (acquisition)",
        "present": "turns the needle toward the stereo camera (presentation)",
        "position": "moves the needle to the handover pose (positioning)",
        "grasp": "grasp:",
        "correct": "corrects its grasp along",
        "close": "closes its jaws on the needle",
        "release": "opens its jaws and lets go",
        "check": "checks the hold:",
        "failed": "FAILED:",
        "stopped": "stopped:",
    }
    modes = {
        "P": "presentation: the needle was not presented for a grasp",
        "X": "grasp positioning: the receiver's jaws missed the wire along x",
        "Y": "grasp positioning: the receiver's jaws missed the wire along y",
    }

    def event_line(t: float, e: HandoverEvent) -> str:
        details = [f"step {e.iteration}"] if e.iteration else []
        if np.isfinite(e.update_size):
            unit = "mm" if e.phase == "correct" else "rad"
            size = 1000 * e.update_size if unit == "mm" else e.update_size
            details.append(f"update {size:.3g} {unit}")
        if e.inliers:
            details.append(f"{e.inliers} inliers")
        text = f"{e.arm} {doing.get(e.phase, e.phase)} {e.text}".rstrip()
        return f"[{t:6.2f} s] {text}" + (f" ({', '.join(details)})" if details else "")

    class LiveEvents(TrialRecorder):
        """Prints each phase event as the trial runs (and records nothing)."""

        def wrap_cameras(self, cameras: MappingType[str, Camera]) -> dict[str, Camera]:
            return dict(cameras)

        def wrap_observer(self, observer: Observer) -> Observer:
            return observer

        def event(self, e: HandoverEvent) -> None:
            print(event_line(self.now_s, e), flush=True)

    _scene(config, needle, seed)
    start = time.perf_counter()
    world = _world(bench)
    receiver = other_arm(giver)
    label = StartConfiguration.from_id(config).label()
    print(f"HOUSTON demo: configuration {config} ({label}), needle {needle}, {giver} -> {receiver}")
    t0 = time.perf_counter()
    outcome = run_trial(world, config, giver, method, needle, seed, 1, LiveEvents())
    wall_s, total_s = time.perf_counter() - t0, time.perf_counter() - start
    radius_mm = 1000 * needle_by_id(needle).radius_m
    if outcome.success:
        verdict = f"SUCCESS: {receiver} holds the needle"
    else:
        mode = outcome.failure_mode or "?"
        verdict = f"FAILURE: mode {mode} ({modes.get(mode, 'unknown')}), in the {outcome.failure_phase} phase"
    perceived = "saw the handover succeed" if outcome.perceived_success else "saw it fail"
    print(f"{verdict} (scorer: ground truth); the controller {perceived}.")
    print(
        f"What it did: in start configuration {config} ({label}; seed {seed}), {giver} ({side[giver]} arm) "
        f"handed needle {needle} (radius {radius_mm:.2f} mm) to {receiver} ({side[receiver]} arm) with "
        f"method {METHODS[method].label} ({METHODS[method].description}). It took "
        f"{outcome.sim_s_per_handover:.2f} simulated s in {wall_s:.2f} wall s "
        f"({total_s:.2f} wall s with the simulator's start-up)."
    )


def format_grid(outcomes: list[HandoverOutcome]) -> list[str]:
    """Per-configuration table and overall success rate of a grid run."""
    givers = sorted({o.giver for o in outcomes})
    header = f"{'id':>3} {'configuration':24s} " + " ".join(f"{g + '->':>10s}" for g in givers)
    lines = [header]
    by_key = {(o.config_id, o.giver): o for o in outcomes}
    for cid in sorted({o.config_id for o in outcomes}):
        label = next(o.label for o in outcomes if o.config_id == cid)
        cells = []
        for g in givers:
            o = by_key.get((cid, g))
            cells.append(f"{'-' if o is None else ('ok' if o.success else 'MISS'):>10s}")
        lines.append(f"{cid:>3} {label:24s} " + " ".join(cells))
    n_ok = sum(o.success for o in outcomes)
    sim_s = sum(o.sim_time_s for o in outcomes)
    lines.append(
        f"open-loop success: {n_ok}/{len(outcomes)} = {n_ok / max(len(outcomes), 1):.1%} "
        f"({sim_s:.0f} simulated s)"
    )
    return lines


def grid(
    needle: int = 1,
    seed: int = 0,
    cable_scale: float = 1.0,
    bench: Path | None = None,
) -> None:
    """Open-loop scripted handover in all 28 configurations, both directions; prints success.

    Args:
        needle: needle id, 1..4 (1: the training needle)
        seed: random seed, an integer >= 0
        cable_scale: factor on the simulated cable-driven error, >= 0 (0: none)
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.datasets.open_loop_handover import scripted_grid
    from houston.sim.rig import sim_rig

    _scene(needle=needle, seed=seed)
    world = _world(bench, cable_scale)
    for line in format_grid(scripted_grid(sim_rig(world), needle_id=needle, seed=seed)):
        print(line)


def bench_sim(
    repeats: int = 3,
    camera_scale: float = 1.0,
    bench_file: Path | None = None,
) -> None:
    """Render, physics, reset and handover speed of the simulator; cameras at their configured
    resolutions unless `--camera-scale`.

    Args:
        repeats: timed runs per figure, >= 1
        camera_scale: factor on every camera's resolution, in (0, 4]
        bench_file: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.bench.sim import bench_sim as run_bench_sim

    _at_least("repeats", repeats, 1)
    world = _world(bench_file, camera_scale=camera_scale)
    for line in run_bench_sim(world, repeats=repeats).lines(world):
        print(line)


def bench_bus(
    endpoint: str = "tcp/127.0.0.1:7450",
    duration_s: float = 10.0,
) -> None:
    """Camera streams at 30 Hz between two processes over the bus, and CDR encode/decode times.

    Args:
        endpoint: endpoint the two local processes meet on, tcp/HOST:PORT (keep it loopback)
        duration_s: seconds of streaming, > 0
    """
    from houston.server.bench.bus import bench_bus as run_bench_bus

    _endpoint("endpoint", endpoint)
    _positive("duration-s", duration_s)
    for line in run_bench_bus(endpoint, duration_s).lines():
        print(line)


def bench_console(
    configs: tuple[int, ...] = (5, 12, 20),
    hogs: int = 2,
    browser: bool = True,
) -> None:
    """Full handovers from the console over the bus, as an operator starts them: wall time, arm
    state rate and the view's refresh rate, idle and beside CPU-bound processes.

    Args:
        configs: start configurations to hand over in, ids 0..27 each
        hogs: CPU-bound processes beside the console under load, 0..16
        browser: show the page in Chromium (if Playwright and Chromium are installed), as a lab PC does
    """
    from houston.server.bench.console import bench_console as run_bench_console

    if not configs or any(not 0 <= c < N_CONFIGURATIONS for c in configs):
        raise HoustonError(f"--configs must be configuration ids 0..{N_CONFIGURATIONS - 1}, got {configs}")
    _hogs(hogs)
    for line in run_bench_console(configs, hogs, browser).lines():
        print(line)


def bench_deadlines(hogs: int = 2) -> None:
    """The wall-clock promises, each against its target, idle and beside CPU-bound processes:
    the simulator faster than real time, a dead or hung node read DISABLED within the freshness
    rule, the console stopped by a signal at any moment within its limit.

    Args:
        hogs: CPU-bound processes beside the cases under load, 0..16 (0: idle only)
    """
    from houston.server.bench.deadlines import bench_deadlines as run_bench_deadlines

    _hogs(hogs)
    result = run_bench_deadlines(hogs)
    for line in result.lines():
        print(line)


def bench_faults(
    fuzz_per_key: int = 1000,
    eval_kills: int = 10,
    collect_kills: int = 20,
    labeller_kills: int = 20,
    flood_messages: int = 1000,
    soak_handovers: int = 200,
    seed: int = 0,
) -> None:
    """The fault suite: bus fuzz, kill -9 of eval, collect, the console while it labels and the
    simulator node, websocket abuse, loopback-only listening, bad input to every command, a soak;
    prints one row per case.

    Args:
        fuzz_per_key: malformed samples on each bus command and query key, >= 1
        eval_kills: kill -9 of houston eval at random moments, >= 1
        collect_kills: kill -9 of houston collect at random moments, >= 1
        labeller_kills: kill -9 of houston console while a browser labels (about 30 s each), >= 0 (0: not run)
        flood_messages: malformed websocket messages sent to the console, >= 1
        soak_handovers: consecutive handovers of the soak (about 12 s each), >= 0 (0: no soak)
        seed: random seed, an integer >= 0
    """
    from houston.server.bench.faults import FaultConfig, faults_markdown
    from houston.server.bench.faults import bench_faults as run_bench_faults

    for option, value in (
        ("fuzz-per-key", fuzz_per_key),
        ("eval-kills", eval_kills),
        ("collect-kills", collect_kills),
        ("flood-messages", flood_messages),
    ):
        _at_least(option, value, 1)
    _at_least("seed", seed, 0)
    _at_least("soak-handovers", soak_handovers, 0)
    _at_least("labeller-kills", labeller_kills, 0)
    config = FaultConfig(
        fuzz_per_key=fuzz_per_key,
        eval_kills=eval_kills,
        collect_kills=collect_kills,
        labeller_kills=labeller_kills,
        flood_messages=flood_messages,
        soak_handovers=soak_handovers,
        seed=seed,
    )
    results = run_bench_faults(config)
    for line in faults_markdown(results):
        print(line)
    if not all(r.passed for r in results):
        raise HoustonError("a fault case did not hold (marked **no** above)")


def bench_perception(
    scenes: int = 40,
    seed: int = 0,
    weights: Path | None = None,
    bench_file: Path | None = None,
    renderer: str = "all",
    empty_scenes: int = 10,
    speed: bool = True,
    speed_repeats: int = 3,
) -> None:
    """The stereo RGB estimator and the depth baseline on fresh renders, side by side per renderer;
    then the segmentation speed table (backends and variants x window, 1280x720 and 2208x1242
    pairs x idle and beside a CPU hog) against the speed targets, each met or missed.

    Args:
        scenes: fresh bench scenes to render, >= 1
        seed: random seed, an integer >= 0
        weights: segmentation weights, .pt (its .onnx beside it) or .onnx; none: shipped, and No-Sim-Data's
        bench_file: file path of a bench TOML; none: the shipped core/bench.toml
        renderer: pybullet (trained on), raycast (ray caster, random looks), raycast-bench (bench look) or all
        empty_scenes: scenes without a needle, for false positives, >= 0
        speed: print the segmentation speed table too (--no-speed: leave it out)
        speed_repeats: timings per variant, pair and condition in the speed table, 1..1000 (median printed)
    """
    from houston.perception.estimator import StereoNeedleEstimator
    from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, shipped_weights
    from houston.server.bench.perception import bench_perception as run_bench_perception
    from houston.server.bench.segmentation_speed import SpeedConfig, rendered_pairs, run_speed_bench
    from houston.sim.renderers import renderer_names

    _at_least("scenes", scenes, 1)
    _at_least("seed", seed, 0)
    _at_least("empty-scenes", empty_scenes, 0)
    speed_config = SpeedConfig(repeats=speed_repeats)
    renderers = renderer_names(renderer)
    world = _world(bench_file)
    estimators = {"stereo RGB": StereoNeedleEstimator(Segmenter(weights, threads=2))}
    if weights is None:
        estimators["stereo RGB, No-Sim-Data"] = StereoNeedleEstimator(
            Segmenter(shipped_weights(NO_SIM_WEIGHTS))
        )
    result = run_bench_perception(
        world, estimators, scenes, seed, renderers=renderers, empty_scenes=empty_scenes
    )
    for line in result.lines():
        print(line)
    if speed:
        for line in run_speed_bench(*rendered_pairs(world, seed=seed), weights, speed_config).lines():
            print(line)


def snapshot(
    out: Path,
    stereo: bool = False,
    camera: Literal["stereo_left", "stereo_right", "overhead"] | None = None,
    config: int = 0,
    giver: ArmName = "PSM1",
    needle: int = 1,
    present: bool = True,
    seed: int = 0,
    camera_scale: float = 1.0,
    bench: Path | None = None,
) -> None:
    """Render one camera of the bench to a PNG, after the giver presents the needle; `--stereo`
    writes the rectified stereo pair into the folder OUT instead (left.png, right.png, left.yaml,
    right.yaml, gripper.json with the gripper's encoder position and the needle's truth), the
    input of `houston estimate --dir OUT`.

    Args:
        out: file path of the PNG to write; with --stereo: the folder to write the pair into (made if new)
        stereo: write the stereo pair, its camera_info YAMLs and gripper.json into the folder OUT
        camera: the camera, stereo_left, stereo_right or overhead (not with --stereo); none: stereo_left
        config: start configuration id, 0..27
        giver: the arm that presents the needle, PSM1 or PSM2
        needle: needle id, 1..4 (1: the training needle)
        present: present the needle first; --no-present: the start pose
        seed: random seed of the arms' cable error, an integer >= 0
        camera_scale: factor on every camera's resolution, in (0, 4]
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.datasets.snapshot import render_snapshot, render_stereo_snapshot

    _scene(config, needle, seed)
    if stereo and camera is not None:
        raise HoustonError("--camera names one camera; --stereo writes both stereo cameras: give one of them")
    if stereo:
        _output_folder("out", out)
    else:
        _output_file("out", out)
    world = _world(bench, camera_scale=camera_scale)
    if stereo:
        written = render_stereo_snapshot(world, out, config, giver, needle, present, seed)
        print(f"wrote {out}: {', '.join(path.name for path in written)}")
        return
    render_snapshot(world, out, camera or "stereo_left", config, giver, needle, present, seed)
    print(f"wrote {out}")


def sim(
    listen: str = DEFAULT_ENDPOINT,
    connect: tuple[str, ...] = (),
    realtime_factor: float = 1.0,
    camera_rate_hz: float = 10.0,
    camera_scale: float = 1.0,
    config: int = 0,
    giver: ArmName = "PSM1",
    needle: int = 1,
    seed: int = 0,
    bench: Path | None = None,
) -> None:
    """Run the simulator as a bus node (dVRK CRTK topics, ROS 2 CDR over zenoh) until Ctrl-C.

    Args:
        listen: endpoint the node listens on, tcp/HOST:PORT
        connect: further endpoints to connect to, tcp/HOST:PORT each
        realtime_factor: simulated s per wall s, 0..100 (0: paused; only sim/step advances time)
        camera_rate_hz: camera publication rate in Hz, > 0
        camera_scale: factor on every camera's resolution, in (0, 4]
        config: start configuration id, 0..27
        giver: the arm that presents the needle, PSM1 or PSM2
        needle: needle id, 1..4 (1: the training needle)
        seed: random seed, an integer >= 0
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.bus.sim_node import NodeConfig, serve_forever

    for option, endpoint in (("listen", listen), *(("connect", c) for c in connect)):
        _endpoint(option, endpoint)
    if not (np.isfinite(realtime_factor) and 0 <= realtime_factor <= 100):
        raise HoustonError(f"--realtime-factor must be in 0..100, got {realtime_factor}")
    _positive("camera-rate-hz", camera_rate_hz)
    _scene(config, needle, seed)
    world = _world(bench, camera_scale=camera_scale)
    world.reset(config, needle_id=needle, seed=seed, giver=giver)
    serve_forever(
        world, node_bus(listen, connect), NodeConfig(realtime_factor, camera_rate_hz=camera_rate_hz)
    )


def robot(
    connect: str = DEFAULT_ENDPOINT,
    prefix: str = "",
    timeout_s: float = 5.0,
    bench: Path | None = None,
) -> None:
    """Check a dVRK (through zenoh-bridge-ros2dds) or a simulator node on the bus: print each
    arm's state and tool position, and which camera topics are flowing.

    Args:
        connect: endpoint of the bridge or the simulator node, tcp/HOST:PORT
        prefix: key prefix, the bridge's namespace without '/' at either end (e.g. dvrk); empty: none
        timeout_s: seconds to wait for the arms, > 0
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.bus.robot_check import check_robot

    _endpoint("connect", connect)
    _positive("timeout-s", timeout_s)
    lines, ok = check_robot(client_bus(connect, prefix=prefix), load_bench_config(bench), timeout_s)
    for line in lines:
        print(line)
    if not ok:
        raise BusUnavailable("no arm answered on the bus; see the README's 'Real robot' steps")


def datagen(
    out: Path,
    floating: int = 2000,
    in_gripper: int = 200,
    seed: int = 0,
    bench: Path | None = None,
    in_gripper_randomised: float = 0.5,
) -> None:
    """Render the segmentation data sets (floating and in-gripper needles) into OUT; resumes.

    Args:
        out: folder to write the two sets into (what is there already is kept)
        floating: floating-needle stereo pairs, >= 0
        in_gripper: in-gripper needle stereo pairs, >= 0
        seed: random seed, an integer >= 0
        bench: file path of a bench TOML; none: the shipped core/bench.toml
        in_gripper_randomised: share of in-gripper pairs in a randomised look (drape, light, tools), 0..1
    """
    from houston.server.datasets.segmentation_data import DatagenConfig, generate

    _at_least("floating", floating, 0)
    _at_least("in-gripper", in_gripper, 0)
    _at_least("seed", seed, 0)
    _output_folder("out", out)
    sizes = generate(
        out,
        DatagenConfig(
            floating=floating, in_gripper=in_gripper, seed=seed, in_gripper_randomised=in_gripper_randomised
        ),
        _world(bench),
    )
    print(", ".join(f"{kind}: {n} pairs" for kind, n in sizes.items()) + f" in {out}")


def train_segmentation(
    data: Path,
    out: Path,
    pretrain_epochs: int = 4,
    finetune_epochs: int = 20,
    seed: int = 0,
    no_sim: bool = False,
    floating_share: float = 0.5,
    augment: bool = True,
    threads: int = 2,
    crop_px: int = 128,
) -> None:
    """Train the segmentation network: pre-train on floating needles, fine-tune on in-gripper
    ones (with a share of floating ones), camera effects drawn on every crop; OUT is the weights
    file, written with its manifest (.json) and ONNX export (.onnx).

    Args:
        data: folder made by `houston datagen` (floating/ and in_gripper/)
        out: file path of the weights to write (.pt)
        pretrain_epochs: epochs on the floating set, >= 0
        finetune_epochs: epochs on the in-gripper set, >= 0
        seed: random seed, an integer >= 0
        no_sim: the No-Sim-Data ablation: bench-look in-gripper needles only, for as many steps
        floating_share: share of fine-tuning crops from the floating set, 0 <= share < 1
        augment: draw camera effects (zoom, colour, blur, noise, JPEG) on the crops
        threads: CPU threads for torch, 1..64
        crop_px: side of the square training crops in px, a multiple of 4 within 32..512
    """
    _training_extra("train segmentation")
    _at_least("pretrain-epochs", pretrain_epochs, 0)
    _at_least("finetune-epochs", finetune_epochs, 0)
    _at_least("seed", seed, 0)
    _check_threads(threads)
    if not 0.0 <= floating_share < 1.0:
        raise HoustonError(f"--floating-share must be within [0, 1), got {floating_share}")
    _input_folder("data", data)
    _output_file("out", out, new_folders=True)
    from houston.perception.train_seg import TrainConfig
    from houston.perception.train_seg import train_segmentation as run_train_segmentation

    config = TrainConfig(
        pretrain_epochs=pretrain_epochs,
        finetune_epochs=finetune_epochs,
        seed=seed,
        no_sim=no_sim,
        finetune_floating_share=floating_share,
        augment_camera=augment,
        threads=threads,
        crop_px=crop_px,
    )
    manifest = run_train_segmentation(data, out, config)
    print(f"wrote {out}: held-out in-gripper IoU {manifest['iou_in_gripper_val']:.3f}")


def train_grasp(
    data: Path,
    out: Path,
    seed: int = 0,
    only: tuple[str, ...] = (),
    threads: int = 2,
    grasp_epochs: int | None = None,
) -> None:
    """Train the grasp-policy ensembles and the Shared baseline; OUT is the folder for
    grasp_{arm}_{axis}.pt. `--only` trains some of them, e.g. one arm per process.

    Args:
        data: folder of demonstrations (`houston collect` or the console's labels)
        out: folder to write the ensembles into
        seed: random seed, an integer >= 0
        only: ensembles to train, names ARM_AXIS (PSM1_x, PSM1_y, PSM1_xy, PSM2_x, ...); empty: all
        threads: CPU threads for torch, 1..64
        grasp_epochs: epochs per ensemble member, >= 1; none: GraspTrainConfig's default
    """
    _training_extra("train grasp")
    _at_least("seed", seed, 0)
    _check_threads(threads)
    if grasp_epochs is not None:
        _at_least("grasp-epochs", grasp_epochs, 1)
    _input_folder("data", data)
    _output_folder("out", out)
    from houston.control.train_grasp import GraspTrainConfig
    from houston.control.train_grasp import train_grasp as run_train_grasp

    config = GraspTrainConfig(seed=seed, only=only, threads=threads)
    if grasp_epochs is not None:
        config = replace(config, epochs=grasp_epochs)
    for name, m in run_train_grasp(data, out, config).items():
        print(f"{name}: {m['train_samples']} demonstrations, held-out accuracy {m['val_accuracy']:.3f}")


def collect(
    out: Path,
    demos: int = 100,
    seed: int = 0,
    bench: Path | None = None,
    arms: tuple[ArmName, ...] = ("PSM1", "PSM2"),
    threads: int = 1,
) -> None:
    """Collect grasp demonstrations in the simulator (automatic offsets from a correct grasp
    position) into OUT, with each of `--arms` receiving (one arm per process and folder runs
    them side by side); resumes.

    Args:
        out: folder of the demonstration dataset (what is there already is kept)
        demos: demonstrations per receiving arm, >= 1
        seed: random seed, an integer >= 0
        bench: file path of a bench TOML; none: the shipped core/bench.toml
        arms: the receiving arms, one or both of PSM1 PSM2
        threads: CPU threads for perception, 1..64 (1 lets collectors run side by side, one per core)
    """
    from houston.perception.onnx_session import set_default_threads
    from houston.server.datasets.demonstrations import collect_demonstrations

    _at_least("demos", demos, 1)
    _at_least("seed", seed, 0)
    _check_threads(threads)
    set_default_threads(threads)
    if not arms:
        raise HoustonError("--arms must name at least one of PSM1 PSM2")
    _output_folder("out", out)
    counts = collect_demonstrations(_world(bench), out, demos_per_arm=demos, seed=seed, receivers=arms)
    print(", ".join(f"{arm}: {n} labelled crops" for arm, n in sorted(counts.items())) + f" in {out}")


# tyro needs the choices as a type; they are the registry's names, so a new method is offered at once.
MethodName = Literal[METHOD_NAMES]  # type: ignore[valid-type]  # built from the methods registry


def handover(
    config: int = 0,
    from_: Annotated[Literal["left", "right"], tyro.conf.arg(name="from")] = "left",
    needle: int = 1,
    method: MethodName = "houston",
    seed: int = 0,
    repeat: int = 1,
    json: bool = False,
    bench: Path | None = None,
) -> None:
    """Run handovers headless in the simulator from perception and print the scored outcome.
    Methods: see `houston.control.methods.METHODS` (houston: learned x/y grasp correction).

    Args:
        config: start configuration id, 0..27
        from_: the giving arm, left (PSM1) or right (PSM2)
        needle: needle id, 1..4 (1: the training needle)
        method: the method, a name of the methods registry
        seed: random seed, an integer >= 0
        repeat: handovers in the trial, >= 1
        json: print the outcome as one JSON object
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    import json as json_module

    from houston.server.eval.trial import run_trial

    _at_least("repeat", repeat, 1)
    _scene(config, needle, seed)
    giver = "PSM1" if from_ == "left" else "PSM2"
    outcome = run_trial(_world(bench), config, giver, method, needle, seed, repeat)
    if json:
        print(json_module.dumps(outcome.to_json()))
        return
    for line in outcome.events:
        print(line)
    verdict = (
        "SUCCESS" if outcome.success else f"FAILURE (mode {outcome.failure_mode}, in {outcome.failure_phase})"
    )
    print(
        f"{verdict}: {outcome.handovers} handover(s), "
        f"{outcome.sim_s_per_handover:.1f} simulated s per handover, "
        f"perceived success {outcome.perceived_success}"
    )


_PAIR_OPTIONS = ("left", "right", "left-info", "right-info")


def _estimate_folders(
    folder: Path, radius: float | None, weights: Path | None, json: bool, full_frame: bool
) -> None:
    """`houston estimate --dir`: every snapshot under `folder`, one line each, then the summary;
    HoustonError at the end where a pair could not be read."""
    import json as json_module

    from tqdm import tqdm

    from houston.perception.pair_folder import pair_folders
    from houston.server.datasets.pair_estimates import (
        FolderSummary,
        check_radius,
        estimate_pair_folder,
        make_estimator,
    )

    if radius is not None:
        check_radius(radius)
    folders = pair_folders(folder)
    estimator = make_estimator(weights)
    results = []
    for pair in tqdm(folders, desc="estimate", unit="pair", disable=None):  # a bar on a terminal only
        result = estimate_pair_folder(pair, estimator, radius, full_frame)
        results.append(result)
        tqdm.write(json_module.dumps(result.to_json()) if json else result.line())
    summary = FolderSummary.of(results)
    print(json_module.dumps(summary.to_json()) if json else summary.line())
    if summary.unreadable:
        raise HoustonError(f"{summary.unreadable} of {summary.pairs} pairs not estimated: see their lines")


def estimate(
    left: Path | None = None,
    right: Path | None = None,
    left_info: Path | None = None,
    right_info: Path | None = None,
    radius: float | None = None,
    gripper: str | None = None,
    weights: Path | None = None,
    json: bool = False,
    dir_: Annotated[Path | None, tyro.conf.arg(name="dir")] = None,
    full_frame: bool = False,
) -> None:
    """Estimate the needle from a rectified stereo pair and ROS camera_info YAML files; prints
    centre, normal and tip in the left camera's optical frame (m). `--dir DIR` instead estimates
    every `houston snapshot --stereo` folder in DIR (DIR itself, or its subfolders in sorted
    order) in one process: one line per pair, its errors where its gripper.json holds the truth,
    and a summary; a pair that cannot be read is reported on its line, the others go on, and the
    exit status is then 2.

    Args:
        left: file path of the rectified left image (PNG); not with --dir
        right: file path of the rectified right image (PNG), the left one's size; not with --dir
        left_info: file path of a ROS camera_info YAML of the left camera; not with --dir
        right_info: file path of a ROS camera_info YAML of the right camera; not with --dir
        radius: needle radius in metres, 0.001..0.05; none: with --dir, each pair's gripper.json radius_m
        gripper: gripper in the left optical frame, X,Y,Z in m: search its windows, tip nearest it; none: none
        weights: segmentation weights, .pt (its .onnx beside it) or .onnx; none: the shipped ones
        json: print the result as one JSON object (--dir: one per pair, then the summary)
        dir_: folder of one `houston snapshot --stereo` pair, or of subfolders each holding one
        full_frame: segment whole frames even with a gripper position from --gripper or gripper.json
    """
    import json as json_module

    from houston.server.datasets.pair_estimates import check_radius, estimate_files, parse_point

    files = dict(zip(_PAIR_OPTIONS, (left, right, left_info, right_info), strict=True))
    given = [f"--{option}" for option, path in files.items() if path is not None]
    if dir_ is not None:
        if given or gripper is not None:
            extra = ", ".join([*given, *(["--gripper"] if gripper is not None else [])])
            raise HoustonError(
                f"--dir and {extra} are alternatives: --dir reads each pair's files and gripper.json "
                "from its folder; give --dir or the four files"
            )
        _estimate_folders(dir_, radius, weights, json, full_frame)
        return
    if not given:
        raise HoustonError("give --dir DIR, or --left, --right, --left-info and --right-info")
    missing = [f"--{option}" for option, path in files.items() if path is None]
    if missing:
        raise HoustonError(
            f"--left, --right, --left-info and --right-info go together: missing {', '.join(missing)}"
        )
    if radius is None:
        raise HoustonError(
            "--radius (the needle radius in metres, 0.001..0.05) is required with --left/--right"
        )
    check_radius(radius)
    assert left and right and left_info and right_info
    point = parse_point(gripper) if gripper is not None else None
    state = estimate_files(left, right, left_info, right_info, radius, point, weights, full_frame)
    if json:
        print(json_module.dumps(state.to_json()))
    elif state.found:
        print(f"needle found: centre {state.center} m, normal {state.normal}, tip {state.tip}")
        print(f"{state.inliers} inliers of {state.points} points, confidence {state.confidence:.2f}")
    else:
        print(f"no needle: {state.reason}")


def export(
    model_format: tyro.conf.Positional[Literal["onnx"]], weights: Path, out: Path | None = None
) -> None:
    """Export a checkpoint, segmentation weights or a grasp-policy ensemble, to the ONNX model
    the runtime runs (`houston export onnx`), with its manifest (.onnx.json) beside it; needs the
    train extra.

    Args:
        model_format: the format to export to: onnx
        weights: file path of the checkpoint (.pt)
        out: file path of the ONNX model to write (.onnx); none: beside the checkpoint
    """
    _training_extra("export onnx")
    from houston.control.grasp_export import export_checkpoint

    if not weights.is_file():
        what = "is a folder" if weights.exists() else "does not exist"
        raise HoustonError(f"--weights {weights} {what}")
    if out is not None:
        if out.suffix != ".onnx":
            raise HoustonError(f"--out {out} must end in .onnx")
        _output_file("out", out)
    path = export_checkpoint(weights, out)
    print(f"wrote {path} and {path.with_suffix('.onnx.json').name}")


def keys() -> None:
    """Print the table of every bus key: name, ROS 2 type, direction, rate."""
    print(key_table_markdown())


def urdf(out: Path) -> None:
    """Write the PSM URDF generated from the DH table.

    Args:
        out: file path of the URDF to write
    """
    _output_file("out", out)
    try:
        out.write_text(psm_urdf())
    except OSError as exc:
        raise HoustonError(f"--out {out}: cannot write it ({exc.strerror or exc})") from None
    print(f"wrote {out}")


def evaluate(
    suite: Literal["single", "multi", "unseen", "all", "report"],
    /,
    out: Path,
    workers: int = 2,
    methods: tuple[MethodName, ...] = METHOD_NAMES,
    trials: int | None = None,
    seed: int = 0,
    record: Literal["failures", "all", "none"] = "failures",
    configs: tuple[int, ...] | None = None,
    compare: Path | None = None,
    ray: str | None = None,
) -> None:
    """Run the paper's experiments in simulation into OUT (resumable: run the same command again
    after a kill) and write OUT/report.md, OUT/results.json and plots. By default the paper's
    trial counts (HOUSTON and HOUSTON verified 224, Open Loop and No Sim Data 56, Shared and
    Depth-Based 28, unseen needles 28 each, multi 5 + 5); multi and unseen run the first method
    (HOUSTON by default) and HOUSTON verified when it is among the methods.
    `houston eval report --out DIR --compare DIR2` runs nothing and rewrites DIR's report with a
    second run (another seed) beside it. `--ray auto` (or a lab cluster's HOST:PORT) runs the
    trials on a Ray cluster into the same OUT, one simulator per actor.

    Args:
        suite: which experiments, single, multi, unseen or all; report: run nothing, write the report
        out: folder of the trials and the report (run again to resume)
        workers: simulators, >= 1: worker processes here, or Ray actors with --ray
        methods: methods to compare, names in the methods registry (multi, unseen: first and houston_verified)
        trials: passes K over the 28 configurations for every method, >= 1 (quick); none: the paper's counts
        seed: random seed, an integer >= 0
        record: which trials to record (MCAP), failures, all or none
        configs: configuration ids for single and unseen, each 0..27; none: all 28
        compare: folder of a second run (e.g. another --seed) to show beside this one; none: no second run
        ray: Ray cluster for the trials (ray extra): auto, HOST:PORT or ray://HOST:PORT; none: local processes
    """
    from houston.server.eval.evaluate import EvalConfig, run_eval
    from houston.server.eval.report import load_run, write_report
    from houston.server.recordings.results import RUN, ResultStore, read_run_json

    if out.exists() and not out.is_dir():
        raise HoustonError(f"--out {out} is a file; name a folder (new or of an earlier run)")
    _output_folder("out", out)
    _at_least("seed", seed, 0)
    if trials is not None:
        _at_least("trials", trials, 1)
    if compare is not None:
        load_run(compare)  # refuse a folder that holds no run before running anything
    if suite == "report":
        records = ResultStore(out).records()
        if not records or not (out / RUN).exists():
            raise HoustonError(
                f"eval report: {out} holds no finished trials; run `houston eval` into it first"
            )
    else:
        cfg = EvalConfig(suite, tuple(methods), trials, seed, workers, record, configs, ray)
        records = run_eval(cfg, out)
    command = (
        "houston eval " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["eval"] else f"houston eval {suite}"
    )
    run = read_run_json(out / RUN)
    report = write_report(out, records, run, command, compare)
    print(f"{len(records)} trials in {out}; report: {report}")


def console(
    robot: bool = False,
    connect: str = "",
    host: str = "127.0.0.1",
    port: int = 8080,
    method: MethodName = "houston",
    demos: Path | None = None,
    bench: Path | None = None,
) -> None:
    """The operator console in the browser. By default it starts the simulator as a bus node and
    serves http://127.0.0.1:8080; `--robot` connects to a dVRK on the bus (`--connect`) instead.
    Labelled demonstrations go to DEMOS. There is no authentication: keep `--host` on loopback.
    Ctrl-C or SIGTERM stops the console and its simulator node within 2 s.

    Args:
        robot: connect to a dVRK on the bus instead of starting the simulator
        connect: bus endpoint, tcp/HOST:PORT; empty: tcp/127.0.0.1:7447 with --robot, else a free local port
        host: address to serve on, an IP address or host name (no authentication: keep it loopback)
        port: TCP port to serve on, 0..65535 (0: any free port, printed); a taken port is an error
        method: the method the console starts with, a name of the methods registry (the Run tab changes it)
        demos: folder for labelled demonstrations; none: $XDG_DATA_HOME/houston/demos (~/.local/share/...)
        bench: file path of a bench TOML; none: the shipped core/bench.toml
    """
    from houston.server.bus.local_rig import free_local_port
    from houston.server.console.launch import ConsoleLaunch, run_console, serving_port
    from houston.server.data_dir import default_demos_dir

    if connect:
        _endpoint("connect", connect)
    if not 0 <= port <= 65535:
        raise HoustonError(f"--port must be in 0..65535 (0: any free port), got {port}")
    port = serving_port(host, port)
    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: listening on {host}: anyone who can reach it can move the arms (no authentication)")
    load_bench_config(bench)  # a bad bench file is one line before anything starts
    if demos is not None:
        _output_folder("demos", demos)
    endpoint = connect or (DEFAULT_ENDPOINT if robot else f"tcp/127.0.0.1:{free_local_port()}")
    run_console(ConsoleLaunch(robot, endpoint, host, port, method, demos or default_demos_dir(), bench))


DRIVE_BUTTONS = {
    "reset": "Reset",
    "acquire": "Acquire",
    "present": "Present",
    "position": "Position",
    "grasp": "Grasp",
    "handover": "Full handover",
    "stop": "Stop",
}


def _drive_action(action: str) -> tuple[str, int | None]:
    """`reset[:CONFIG]` or another button name, checked before the console is touched."""
    name, colon, arg = action.partition(":")
    if name not in DRIVE_BUTTONS:
        raise HoustonError(f"unknown action {name!r}; expected one of {', '.join(DRIVE_BUTTONS)}")
    if not colon:
        return name, None
    if name != "reset" or not arg.isdigit() or int(arg) >= N_CONFIGURATIONS:
        raise HoustonError(f"action {action!r}: CONFIG must be a configuration id 0..27, after reset only")
    return name, int(arg)


def drive(
    actions: tuple[str, ...],
    /,
    url: str = "http://127.0.0.1:8080",
    timeout_s: float = 300.0,
) -> None:
    """Drive a running console from a script, as a browser would: take control, then press the
    buttons in order (reset[:CONFIG], acquire, present, position, grasp, handover, stop),
    waiting for each to finish; prints the status after each.

    Args:
        actions: buttons in order: reset[:CONFIG 0..27], acquire, present, position, grasp, handover, stop
        url: the console's address, http://HOST:PORT
        timeout_s: seconds to wait for each action to finish, > 0
    """
    from houston.server.console.driver import ConsoleDriver

    steps = [_drive_action(action) for action in actions]
    if not url.startswith(("http://", "https://")):
        raise HoustonError(f"--url must be http://HOST:PORT, got {url!r}")
    _positive("timeout-s", timeout_s)
    client = ConsoleDriver(url, timeout_s=timeout_s)
    try:
        client.click("Take control")
        client.wait_for_text("control: browser")
        for action, (name, config) in zip(actions, steps, strict=True):
            if config is not None:
                client.set("Configuration", config)
            client.click(DRIVE_BUTTONS[name])
            time.sleep(0.5)
            client.wait_for(
                lambda: any(m.startswith("**idle**") for m in client.markdown()),
                f"{action} to finish",
                timeout_s,
            )
            status = next(m for m in client.markdown() if m.startswith("**"))
            print(f"{action}: " + " | ".join(line for line in status.splitlines() if line.strip()))
    finally:
        client.close()


@dataclass(frozen=True)
class Group:
    """A command with subcommands of its own, e.g. `houston bench sim`."""

    help: str
    commands: dict[str, Callable[..., Any]]


COMMANDS: dict[str, Callable[..., Any] | Group] = {
    "console": console,
    "demo": demo,
    "grid": grid,
    "sim": sim,
    "robot": robot,
    "keys": keys,
    "datagen": datagen,
    "train": Group(
        "Train the segmentation network or the grasp-policy ensembles.",
        {"segmentation": train_segmentation, "grasp": train_grasp},
    ),
    "export": export,
    "collect": collect,
    "handover": handover,
    "eval": evaluate,
    "drive": drive,
    "estimate": estimate,
    "bench": Group(
        "Print performance figures of the simulator, the bus or perception.",
        {
            "sim": bench_sim,
            "bus": bench_bus,
            "perception": bench_perception,
            "console": bench_console,
            "faults": bench_faults,
            "deadlines": bench_deadlines,
        },
    ),
    "snapshot": snapshot,
    "urdf": urdf,
}


def _constant(value: Any) -> Callable[[], Any]:
    """A factory that always gives `value` (a nested group's subcommand type)."""
    return lambda: value


def _parse_only(target: Callable[..., Any]) -> Callable[..., Callable[[], Any]]:
    """`target` as tyro reads it (same signature and docstring), giving the call to make rather
    than making it: parsing, usage errors included, ends before the command starts."""

    @functools.wraps(target)
    def parsed(*args: Any, **kwargs: Any) -> Callable[[], Any]:
        return functools.partial(target, *args, **kwargs)

    return parsed


_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_BOX_SIDES = "│ "
_BOX_TITLE = re.compile(r"╭─ (?P<title>.+?) ─")
_RULE = re.compile(r"[─-]{3,}")
_HELP_COMMAND = re.compile(r"houston(?: [\w-]+)* --help")


def usage_error_line(text: str) -> str:
    """A usage error as tyro prints it (a title, the message, where the help is; in a box, or
    without one under rules of dashes) in one line: the message's first paragraph, the title
    where the message lacks it (a title "... error" adds nothing), the help command."""
    lines = [_ANSI.sub("", line).strip().strip(_BOX_SIDES) for line in text.splitlines()]
    titles = [m["title"] for line in lines if (m := _BOX_TITLE.match(line))]
    body = [line for line in lines if not line.startswith(("╭", "╰"))]
    filled = [i for i, line in enumerate(body) if line]
    if not titles and len(filled) > 1 and _RULE.fullmatch(body[filled[1]]):  # a title over a rule
        titles, body = [body[filled[0]]], body[filled[1] + 1 :]
    in_message = itertools.dropwhile(lambda line: not line, body)
    first = list(itertools.takewhile(lambda line: bool(line) and not _RULE.fullmatch(line), in_message))
    message = " ".join(" ".join(first or body).split())
    title = titles[0] if titles else ""
    if title and not title.lower().endswith("error") and title.lower() not in message.lower():
        message = f"{title.lower()}: {message}"
    helps = _HELP_COMMAND.findall(" ".join(body))
    return f"{message} (see `{helps[-1]}`)" if helps else message


def unknown_command(argv: list[str]) -> str | None:
    """What is wrong with `argv`'s command words, if one names no command (`houston nosuch
    --help` would otherwise print the top-level help and exit 0): None when they are right. The
    words before a command's own options: the command, and a group's subcommand."""
    level: Mapping[str, Callable[..., Any] | Group] = COMMANDS
    path = ["houston"]
    if any(word.startswith("--tyro-") for word in argv):
        return None  # tyro's own options (shell completion), whose values are not commands
    for word in argv:
        if word.startswith("-"):
            continue  # above a command only -h / --help, which take no value
        target = level.get(word)
        if target is None:
            named, helps = " ".join([*path[1:], word]), " ".join(path)
            return f"no command {named!r}; {helps}'s commands are {', '.join(level)} (see `{helps} --help`)"
        if not isinstance(target, Group):
            return None
        level, path = target.commands, [*path, word]
    return None


def _parse(argv: list[str] | None) -> Callable[[], Any]:
    """The command line parsed into the command to run; a usage error is one line on stderr
    and then the SystemExit tyro gives (status 2)."""
    problem = unknown_command(sys.argv[1:] if argv is None else argv)
    if problem is not None:
        print(f"houston: error: {problem}", file=sys.stderr)
        raise SystemExit(2)
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            command = tyro.cli(_subcommands(COMMANDS), args=argv, prog="houston")
    except SystemExit as exc:
        if not exc.code:
            sys.stderr.write(captured.getvalue())
            raise
        print(f"houston: error: {usage_error_line(captured.getvalue())}", file=sys.stderr)
        raise SystemExit(exc.code) from None
    sys.stderr.write(captured.getvalue())  # tyro's warnings, if any
    return command


def _subcommands(commands: Mapping[str, Callable[..., Any] | Group]) -> Any:
    """The Union type tyro turns into `commands` as subcommands, groups nested."""
    arms: list[Any] = []
    for name, target in commands.items():
        if isinstance(target, Group):
            nested = _subcommands(target.commands)
            marker = tyro.conf.subcommand(
                name, description=target.help, constructor_factory=_constant(nested)
            )
        else:
            marker = tyro.conf.subcommand(name, constructor=_parse_only(target))
        arms.append(Annotated[Any, marker])
    return Union[tuple(arms)]  # noqa: UP007 (a Union built at run time)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `houston` console script (argv None: sys.argv); the exit status: 0, 2
    for a HoustonError (one line; a usage error: one line, then SystemExit(2)), 130 for Ctrl-C
    or SIGTERM (one line)."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGINT, signal.default_int_handler)
    code = 0
    try:
        _parse(argv)()
    except (Interrupted, KeyboardInterrupt) as exc:
        print(f"houston: interrupted ({exc})" if str(exc) else "houston: interrupted", file=sys.stderr)
        code = 130
        left = [t for t in threading.enumerate() if not t.daemon and t is not threading.main_thread()]
        if argv is None and (left or isinstance(exc, Interrupted)):
            # The process's own command line, closed in order already (Interrupted comes after
            # the command's own shutdown): threads an interrupted startup left behind (a web
            # server, a bus session) and a slow interpreter teardown must not hold the exit up.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    except HoustonError as exc:
        print(f"houston: error: {exc}", file=sys.stderr)
        code = 2
    return code
