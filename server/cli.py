"""The `houston` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import logging
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import tyro

from houston.core.bench import load_bench_config
from houston.core.errors import BusUnavailable, HoustonError
from houston.core.urdf import psm_urdf
from houston.server.bus.keys import key_table_markdown
from houston.server.bus.session import DEFAULT_ENDPOINT, client_bus, node_bus
from houston.server.bus.sim_node import NodeConfig
from houston.server.runs.scripted import HandoverOutcome, Rig, scripted_grid, scripted_handover
from houston.sim.cable_error import CableErrorConfig
from houston.sim.world import SimOptions, SimWorld

ArmName = Literal["PSM1", "PSM2"]


def _world(bench: Path | None, cable_scale: float = 1.0, camera_scale: float = 1.0) -> SimWorld:
    if not (np.isfinite(cable_scale) and cable_scale >= 0):
        raise HoustonError(f"--cable-scale must be a non-negative number, got {cable_scale}")
    if not (np.isfinite(camera_scale) and 0 < camera_scale <= 4):
        raise HoustonError(f"--camera-scale must be in (0, 4], got {camera_scale}")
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
    """Run one open-loop scripted handover in the simulator (headless) and print what happened."""
    world = _world(bench)
    outcome = scripted_handover(
        Rig.in_process(world),
        config,
        giver,
        needle,
        seed,
        on_event=lambda t, text: print(f"[{t:6.2f} s] {text}"),
    )
    print(
        f"{'SUCCESS' if outcome.success else 'FAILURE'}: {outcome.reason} "
        f"({outcome.sim_time_s:.2f} simulated s in {outcome.wall_time_s:.2f} wall s)"
    )
    print(
        "open loop: the receiver grasps where the giver's encoders put the needle, with no visual "
        "correction, so cable-driven error makes most of these miss (see `houston grid`)"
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
    """Open-loop scripted handover in all 28 configurations, both directions; prints success."""
    world = _world(bench, cable_scale)
    for line in format_grid(scripted_grid(Rig.in_process(world), needle_id=needle, seed=seed)):
        print(line)


def bench(
    target: Annotated[Literal["sim", "bus", "perception"], tyro.conf.arg(help="what to benchmark")],
    /,
    repeats: int = 3,
    camera_scale: float = 1.0,
    duration_s: float = 10.0,
    endpoint: str = "tcp/127.0.0.1:7450",
    scenes: int = 40,
    seed: int = 0,
    weights: Path | None = None,
    bench_file: Path | None = None,
) -> None:
    """Print performance figures: `houston bench sim` (render, physics, reset, handover speed;
    cameras at their configured resolutions unless `--camera-scale`), `houston bench bus`
    (camera streams at 30 Hz between two processes, CDR encode/decode times) or
    `houston bench perception` (stereo RGB estimator and depth baseline on fresh renders)."""
    if repeats < 1 or duration_s <= 0 or scenes < 1:
        raise HoustonError("--repeats and --scenes must be >= 1 and --duration-s positive")
    if target == "perception":
        from houston.perception.estimator import StereoNeedleEstimator
        from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, shipped_weights
        from houston.server.runs.bench_perception import bench_perception

        world = _world(bench_file)
        estimators = {"stereo RGB": StereoNeedleEstimator(Segmenter(weights, threads=2))}
        if weights is None:
            estimators["stereo RGB, No-Sim-Data"] = StereoNeedleEstimator(
                Segmenter(shipped_weights(NO_SIM_WEIGHTS))
            )
        result = bench_perception(world, estimators, scenes, seed)
        for line in result.lines():
            print(line)
        return
    if target == "bus":
        from houston.server.runs.bench_bus import bench_bus

        for line in bench_bus(endpoint, duration_s).lines():
            print(line)
        return
    from houston.server.runs.bench_sim import bench_sim

    world = _world(bench_file, camera_scale=camera_scale)
    for line in bench_sim(world, repeats=repeats).lines(world):
        print(line)


def snapshot(
    out: Path,
    camera: Literal["stereo_left", "stereo_right", "overhead"] = "stereo_left",
    config: int = 0,
    giver: ArmName = "PSM1",
    needle: int = 1,
    present: bool = True,
    bench: Path | None = None,
) -> None:
    """Render one camera of the bench to a PNG, after the giver presents the needle."""
    from houston.server.runs.snapshot import render_snapshot

    world = _world(bench)
    render_snapshot(world, out, camera, config, giver, needle, present)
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
    """Run the simulator as a bus node (dVRK CRTK topics, ROS 2 CDR over zenoh) until Ctrl-C."""
    from houston.server.bus.sim_node import serve_forever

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
    arm's state and tool position, and which camera topics are flowing."""
    from houston.server.bus.robot_check import check_robot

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
) -> None:
    """Render the segmentation data sets (floating and in-gripper needles) into OUT; resumes."""
    from houston.server.runs.datagen import DatagenConfig, generate

    sizes = generate(out, DatagenConfig(floating=floating, in_gripper=in_gripper, seed=seed), _world(bench))
    print(", ".join(f"{kind}: {n} pairs" for kind, n in sizes.items()) + f" in {out}")


def train(
    what: Annotated[Literal["segmentation", "grasp"], tyro.conf.arg(help="what to train")],
    /,
    data: Path,
    out: Path,
    pretrain_epochs: int = 4,
    finetune_epochs: int = 20,
    seed: int = 0,
    no_sim: bool = False,
    only: tuple[str, ...] = (),
    threads: int = 2,
    grasp_epochs: int | None = None,
) -> None:
    """Train the segmentation network (`segmentation`: pre-train on floating, fine-tune on
    in-gripper needles, `--no-sim` for the No-Sim-Data ablation; OUT is the weights file) or
    the grasp-policy ensembles (`grasp`: OUT is the folder for grasp_{arm}_{axis}.pt; `--only
    PSM1_x PSM2_xy ...` trains some of them, e.g. one arm per process; `--grasp-epochs`
    overrides GraspTrainConfig's)."""
    if what == "grasp":
        from houston.control.train_grasp import GraspTrainConfig, train_grasp

        config = GraspTrainConfig(seed=seed, only=only, threads=threads)
        if grasp_epochs is not None:
            config = replace(config, epochs=grasp_epochs)
        for name, m in train_grasp(data, out, config).items():
            print(f"{name}: {m['train_samples']} demonstrations, held-out accuracy {m['val_accuracy']:.3f}")
        return
    from houston.perception.train_seg import TrainConfig, train_segmentation

    config = TrainConfig(
        pretrain_epochs=pretrain_epochs, finetune_epochs=finetune_epochs, seed=seed, no_sim=no_sim
    )
    manifest = train_segmentation(data, out, config)
    print(f"wrote {out}: held-out in-gripper IoU {manifest['iou_in_gripper_val']:.3f}")


def collect(
    out: Path,
    demos: int = 100,
    seed: int = 0,
    bench: Path | None = None,
    arms: tuple[ArmName, ...] = ("PSM1", "PSM2"),
) -> None:
    """Collect grasp demonstrations in the simulator (automatic offsets from a correct grasp
    position) into OUT, with each of `--arms` receiving (one arm per process and folder runs
    them side by side); resumes."""
    from houston.server.runs.collect import collect_demonstrations

    counts = collect_demonstrations(_world(bench), out, demos_per_arm=demos, seed=seed, receivers=arms)
    print(", ".join(f"{arm}: {n} labelled crops" for arm, n in sorted(counts.items())) + f" in {out}")


MethodName = Literal["houston", "open_loop", "shared_xy", "no_sim_data", "depth_based"]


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
    Methods: houston (learned x/y grasp correction), open_loop, shared_xy (one network for both
    axes), no_sim_data (segmentation trained without the floating set), depth_based
    (presentation from stereo depth)."""
    import json as json_module

    from houston.server.runs.trial import run_trial

    if repeat < 1:
        raise HoustonError(f"--repeat must be >= 1, got {repeat}")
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


def estimate(
    left: Path,
    right: Path,
    left_info: Path,
    right_info: Path,
    radius: float,
    gripper: str | None = None,
    weights: Path | None = None,
    json: bool = False,
) -> None:
    """Estimate the needle from a rectified stereo pair and ROS camera_info YAML files; prints
    centre, normal and tip in the left camera's optical frame (m)."""
    import json as json_module

    from houston.perception.estimate_files import estimate_files, parse_point

    point = parse_point(gripper) if gripper is not None else None
    state = estimate_files(left, right, left_info, right_info, radius, point, weights)
    if json:
        print(json_module.dumps(state.to_json()))
    elif state.found:
        print(f"needle found: centre {state.center} m, normal {state.normal}, tip {state.tip}")
        print(f"{state.inliers} inliers of {state.points} points, confidence {state.confidence:.2f}")
    else:
        print(f"no needle: {state.reason}")


def keys() -> None:
    """Print the table of every bus key: name, ROS 2 type, direction, rate."""
    print(key_table_markdown())


def urdf(out: Path) -> None:
    """Write the PSM URDF generated from the DH table."""
    out.write_text(psm_urdf())
    print(f"wrote {out}")


def evaluate(
    suite: Annotated[Literal["single", "multi", "unseen", "all"], tyro.conf.arg(help="which experiments")],
    /,
    out: Path,
    workers: int = 2,
    methods: tuple[MethodName, ...] = ("houston", "open_loop", "shared_xy", "no_sim_data", "depth_based"),
    trials: int = 1,
    seed: int = 0,
    record: Literal["failures", "all", "none"] = "failures",
    configs: tuple[int, ...] | None = None,
) -> None:
    """Run the paper's experiments in simulation into OUT (resumable: run the same command again
    after a kill) and write OUT/report.md, OUT/results.json and plots. Multi and unseen run the
    first method (HOUSTON by default); `--trials` is K passes over the 28 configurations."""
    import json as json_module

    from houston.server.runs.evaluate import RUN, EvalConfig, run_eval
    from houston.server.runs.report import write_report

    cfg = EvalConfig(suite, tuple(methods), trials, seed, workers, record, configs)
    records = run_eval(cfg, out)
    command = (
        "houston eval " + " ".join(sys.argv[2:]) if sys.argv[1:2] == ["eval"] else f"houston eval {suite}"
    )
    report = write_report(out, records, json_module.loads((out / RUN).read_text()), command)
    print(f"{len(records)} trials in {out}; report: {report}")


def console(
    robot: bool = False,
    connect: str = "",
    host: str = "127.0.0.1",
    port: int = 8080,
    correction: Literal["houston", "open_loop"] = "houston",
    demos: Path = Path("demos"),
    bench: Path | None = None,
) -> None:
    """The operator console in the browser. By default it starts the simulator as a bus node and
    serves http://127.0.0.1:8080; `--robot` connects to a dVRK on the bus (`--connect`) instead.
    Labelled demonstrations go to DEMOS. There is no authentication: keep `--host` on loopback."""
    import signal
    import threading

    from houston.server.console.app import ConsoleApp
    from houston.server.console.launch import connect_bus_rig, free_local_port, start_sim_node
    from houston.server.console.session import ConsoleConfig, ConsoleSession

    if host not in ("127.0.0.1", "localhost", "::1"):
        print(f"warning: listening on {host}: anyone who can reach it can move the arms (no authentication)")
    bench_config = load_bench_config(bench)
    node = None
    if robot:
        endpoint = connect or DEFAULT_ENDPOINT
    else:
        endpoint = connect or f"tcp/127.0.0.1:{free_local_port()}"
        node = start_sim_node(endpoint, bench)
    print(f"connecting to {'the robot' if robot else 'the simulator'} on {endpoint} ...", flush=True)
    bus_rig = connect_bus_rig(endpoint, bench_config, simulator=not robot, node=node)
    session = ConsoleSession(bus_rig.rig, bus_rig.cameras, ConsoleConfig(correction, demos))
    app = ConsoleApp(session, host, port)
    print(f"HOUSTON console on {app.url} (Ctrl-C to stop)", flush=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):  # both take the simulator node down with us
        signal.signal(sig, lambda *_: stop.set())
    try:
        while not stop.wait(1.0):
            pass
    finally:
        session.close()
        app.close()
        bus_rig.close()


def drive(
    actions: Annotated[tuple[str, ...], tyro.conf.arg(help="e.g. reset:15 acquire present position grasp")],
    /,
    url: str = "http://127.0.0.1:8080",
    timeout_s: float = 300.0,
) -> None:
    """Drive a running console from a script, as a browser would: take control, then press the
    buttons in order (reset[:CONFIG], acquire, present, position, grasp, handover, stop),
    waiting for each to finish; prints the status after each."""
    from houston.server.console.client import ScriptedConsoleClient

    labels = {
        "reset": "Reset",
        "acquire": "Acquire",
        "present": "Present",
        "position": "Position",
        "grasp": "Grasp",
        "handover": "Full handover",
        "stop": "Stop",
    }
    client = ScriptedConsoleClient(url)
    try:
        client.click("Take control")
        client.wait_for_text("control: browser")
        for action in actions:
            name, _, arg = action.partition(":")
            if name not in labels:
                raise HoustonError(f"unknown action {name!r}; expected one of {', '.join(labels)}")
            if name == "reset" and arg:
                client.set("Configuration", int(arg))
            client.click(labels[name])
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


COMMANDS = {
    "console": console,
    "demo": demo,
    "grid": grid,
    "sim": sim,
    "robot": robot,
    "keys": keys,
    "datagen": datagen,
    "train": train,
    "collect": collect,
    "handover": handover,
    "eval": evaluate,
    "drive": drive,
    "estimate": estimate,
    "bench": bench,
    "snapshot": snapshot,
    "urdf": urdf,
}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `houston` console script."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    code = 0
    try:
        tyro.extras.subcommand_cli_from_dict(COMMANDS, args=argv, prog="houston")
    except HoustonError as exc:
        print(f"houston: error: {exc}", file=sys.stderr)
        code = 2
    return code


if __name__ == "__main__":
    sys.exit(main())
