"""`houston bench ...`: the benchmarks, each printing its figures against its targets (met or
missed), and the fault suite."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import tyro

from houston.core.errors import HoustonError
from houston.server.bench.cpu_load import MAX_HOGS
from houston.server.bench.fault_case import FaultConfig
from houston.server.cli.options import (
    BenchFile,
    CameraScale,
    LookOption,
    MethodName,
    Seed,
    at_least,
    check_camera_scale,
    check_endpoint,
    input_folder,
    positive,
    sim_world,
)
from houston.sim.configurations import N_CONFIGURATIONS
from houston.sim.look import LAB_A, Look

if TYPE_CHECKING:
    from houston.server.bench.segmentation_speed import SpeedConfig

__all__ = [
    "BenchBus",
    "BenchConsole",
    "BenchDeadlines",
    "BenchFaults",
    "BenchGrasp",
    "BenchLook",
    "BenchPerception",
    "BenchRegistration",
    "BenchSignIn",
    "BenchSim",
]


def _check_configs(configs: tuple[int, ...]) -> None:
    if not configs or any(not 0 <= c < N_CONFIGURATIONS for c in configs):
        raise HoustonError(f"--configs must be configuration ids 0..{N_CONFIGURATIONS - 1}, got {configs}")


def _check_hogs(hogs: int) -> None:
    if not 0 <= hogs <= MAX_HOGS:
        raise HoustonError(f"--hogs must be in 0..{MAX_HOGS}, got {hogs}")


@dataclass(frozen=True)
class BenchSim:
    """Render, physics, reset and handover speed of the simulator; cameras at their configured
    resolutions unless `--camera-scale`."""

    repeats: int = 3
    """timed runs per figure, >= 1"""
    camera_scale: CameraScale = 1.0
    bench_file: BenchFile = None

    def __post_init__(self) -> None:
        at_least("repeats", self.repeats, 1)
        check_camera_scale(self.camera_scale)

    def run(self) -> None:
        from houston.server.bench.sim import bench_sim

        world = sim_world(self.bench_file, camera_scale=self.camera_scale)
        for line in bench_sim(world, repeats=self.repeats).lines(world):
            print(line)


@dataclass(frozen=True)
class BenchBus:
    """Camera streams at 30 Hz between two processes over the bus, and CDR encode/decode times."""

    endpoint: str = "tcp/127.0.0.1:7450"
    """endpoint the two local processes meet on, tcp/HOST:PORT (keep it loopback)"""
    duration_s: float = 10.0
    """seconds of streaming, > 0"""

    def __post_init__(self) -> None:
        check_endpoint("endpoint", self.endpoint)
        positive("duration-s", self.duration_s)

    def run(self) -> None:
        from houston.server.bench.bus import bench_bus

        for line in bench_bus(self.endpoint, self.duration_s).lines():
            print(line)


@dataclass(frozen=True)
class BenchConsole:
    """Full handovers from the console over the bus, as an operator starts them: wall time, arm
    state rate and the view's refresh rate, idle and beside CPU-bound processes."""

    configs: tuple[int, ...] = (5, 12, 20)
    """start configurations to hand over in, ids 0..27 each"""
    hogs: Annotated[
        int, tyro.conf.arg(help=f"CPU-bound processes beside the console under load, 0..{MAX_HOGS}")
    ] = 2
    browser: bool = True
    """show the page in Chromium (if Playwright and Chromium are installed), as a lab PC does"""

    def __post_init__(self) -> None:
        _check_configs(self.configs)
        _check_hogs(self.hogs)

    def run(self) -> None:
        from houston.server.bench.console import bench_console

        for line in bench_console(self.configs, self.hogs, self.browser).lines():
            print(line)


@dataclass(frozen=True)
class BenchGrasp:
    """The grasp policies' accuracy on stored demonstrations the policies did not train on (a
    `houston collect` with another seed, or a lab's own), per arm and axis, overall and on
    offsets of 1 mm or more across the wire, against issue 40's 97%."""

    data: Path
    """folder of demonstrations (`houston collect --out`, or the console's Label tab)"""
    grasp: Path | None = None
    """folder of grasp-policy ensembles (`houston train grasp --out`); none: the shipped ones"""

    def __post_init__(self) -> None:
        input_folder("data", self.data)
        if self.grasp is not None:
            input_folder("grasp", self.grasp)

    def run(self) -> None:
        from houston.server.bench.grasp_accuracy import grasp_accuracy

        result = grasp_accuracy(self.data, self.grasp)
        if not result.axes:
            raise HoustonError(f"bench grasp: no demonstrations in {self.data}; run `houston collect` first")
        for line in result.lines():
            print(line)


@dataclass(frozen=True)
class BenchRegistration:
    """Is the bench file `houston calibrate` writes closer to the truth than the one it was given?
    `--files` bench files wrong at random (each arm's base and the stereo camera 1-8 mm and
    0.5-4 deg off), each registered in the simulator with the cable error on, as a new user
    would: written only where better on held-out poses. Prints each file's outcome and the
    target (issue 41): every file written is closer, or none is written."""

    files: int = 10
    """bench files to draw, 1..100"""
    poses: int = 15
    """poses per arm, >= 6 (`houston calibrate --poses`)"""
    out: Path = Path("runs/bench-registration")
    """folder for the drawn bench files (made if missing)"""

    def __post_init__(self) -> None:
        if not 1 <= self.files <= 100:
            raise HoustonError(f"--files must be within 1..100, got {self.files}")
        if self.poses < 6:
            raise HoustonError(f"--poses must be >= 6, got {self.poses}")

    def run(self) -> None:
        from houston.server.bench.registration import bench_registration

        self.out.mkdir(parents=True, exist_ok=True)
        result = bench_registration(self.files, self.poses, self.out, lambda line: print(line, flush=True))
        print(result.lines()[-1])


@dataclass(frozen=True)
class BenchLook:
    """What a single handover costs on a lab bench stand-in against pybullet: the same trials
    (each configuration, each arm giving) in both looks, wall time per trial, camera reads and
    the time spent drawing them, idle and beside CPU-bound processes."""

    configs: tuple[int, ...] = (3, 9, 15, 21)
    """start configurations, ids 0..27 each (two trials each: either arm giving)"""
    look: LookOption = field(default_factory=lambda: LAB_A)
    method: MethodName = "houston"
    """the method of every trial, a name of the methods registry"""
    seed: Seed = 0
    hogs: Annotated[
        int,
        tyro.conf.arg(help=f"CPU-bound processes beside the trials under load, 0..{MAX_HOGS} (0: idle only)"),
    ] = 2

    def __post_init__(self) -> None:
        _check_configs(self.configs)
        _check_hogs(self.hogs)
        if self.look.is_pybullet:
            raise HoustonError(
                "--renderer: name the look to hold against pybullet (raycast or raycast-bench)"
            )

    def run(self) -> None:
        from houston.server.bench.look import bench_look

        for line in bench_look((Look(), self.look), self.configs, self.method, self.seed, self.hogs).lines():
            print(line, flush=True)


@dataclass(frozen=True)
class BenchDeadlines:
    """The wall-clock promises, each against its target, idle and beside CPU-bound processes:
    the simulator faster than real time, a dead or hung node read DISABLED within the freshness
    rule, the console stopped by a signal at any moment within its limit."""

    hogs: Annotated[
        int,
        tyro.conf.arg(help=f"CPU-bound processes beside the cases under load, 0..{MAX_HOGS} (0: idle only)"),
    ] = 2

    def __post_init__(self) -> None:
        _check_hogs(self.hogs)

    def run(self) -> None:
        from houston.server.bench.deadlines import bench_deadlines

        for line in bench_deadlines(self.hogs).lines():
            print(line)


@dataclass(frozen=True)
class BenchSignIn:
    """The sign-in gate off loopback (on 127.0.0.2, the "other machine"): every way in without the
    credential (HTTP paths, wrong token, cookie or password, websocket upgrades, a press before
    sign-in) tried TRIES times each and what was served counted; a viewer's presses and what they
    changed; failed sign-ins logged and locked out. Against issue 44's targets."""

    tries: int = 1000
    """tries of each kind, 1..100000"""

    def __post_init__(self) -> None:
        if not 1 <= self.tries <= 100_000:
            raise HoustonError(f"--tries must be within 1..100000, got {self.tries}")

    def run(self) -> None:
        from houston.server.bench.signin import bench_signin

        for line in bench_signin(self.tries).lines():
            print(line)


@dataclass(frozen=True)
class BenchFaults:
    """The fault suite: bus fuzz, kill -9 of eval, collect, the console while it labels and the
    simulator node, websocket abuse, loopback-only listening, bad input to every command, a soak;
    prints one row per case."""

    faults: Annotated[FaultConfig, tyro.conf.arg(name="")] = field(default_factory=FaultConfig)

    def run(self) -> None:
        from houston.server.bench.faults import bench_faults, faults_markdown

        results = bench_faults(self.faults)
        for line in faults_markdown(results):
            print(line)
        if not all(r.passed for r in results):
            raise HoustonError("a fault case did not hold (marked **no** above)")


@dataclass(frozen=True)
class BenchPerception:
    """The stereo RGB estimator and the depth baseline on fresh renders, side by side per renderer;
    then the segmentation speed table (backends and variants x window, 1280x720 and 2208x1242
    pairs x idle and beside a CPU hog) against the speed targets, each met or missed."""

    scenes: int = 40
    """fresh bench scenes to render, >= 1"""
    seed: Seed = 0
    weights: Path | None = None
    """segmentation weights, .pt (its .onnx beside it) or .onnx; none: shipped, and No-Sim-Data's"""
    bench_file: BenchFile = None
    renderer: str = "all"
    """pybullet (trained on), raycast (ray caster, random appearances), raycast-bench (bench's) or all"""
    empty_scenes: int = 30
    """scenes without a needle, for false positives, >= 0"""
    speed: bool = True
    """print the segmentation speed table too (--no-speed: leave it out)"""
    speed_repeats: int = 3
    """timings per variant, pair and condition in the speed table, 1..1000 (median printed)"""
    rectification_scenes: int = 100
    """whole-frame pairs per renderer for the rectification check's counts, >= 0 (0: not run)"""

    def __post_init__(self) -> None:
        from houston.sim.renderers import renderer_names

        at_least("scenes", self.scenes, 1)
        at_least("seed", self.seed, 0)
        at_least("empty-scenes", self.empty_scenes, 0)
        at_least("rectification-scenes", self.rectification_scenes, 0)
        renderer_names(self.renderer)
        self.speed_config()

    def speed_config(self) -> SpeedConfig:
        """The speed table's settings (checked where the options are)."""
        from houston.server.bench.segmentation_speed import SpeedConfig

        return SpeedConfig(repeats=self.speed_repeats)

    def run(self) -> None:
        from houston.perception.coarse_fine import detected_segmenter
        from houston.perception.estimator import StereoNeedleEstimator
        from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, shipped_weights
        from houston.server.bench.perception import bench_perception
        from houston.server.bench.segmentation_speed import rendered_pairs, run_speed_bench
        from houston.sim.renderers import renderer_names

        speed_config = self.speed_config()
        world = sim_world(self.bench_file)
        estimators = {
            "stereo RGB": StereoNeedleEstimator(detected_segmenter(Segmenter(self.weights, threads=2)))
        }
        if self.weights is None:
            estimators["stereo RGB, No-Sim-Data"] = StereoNeedleEstimator(
                detected_segmenter(Segmenter(shipped_weights(NO_SIM_WEIGHTS)))
            )
        renderers = renderer_names(self.renderer)
        result = bench_perception(
            world, estimators, self.scenes, self.seed, renderers=renderers, empty_scenes=self.empty_scenes
        )
        for line in result.lines():
            print(line)
        if self.rectification_scenes:
            from houston.server.bench.rectification import bench_rectification, rectification_lines

            counts = bench_rectification(world, renderers, self.rectification_scenes, self.seed)
            for line in rectification_lines(counts):
                print(line)
        if self.speed:
            pairs = rendered_pairs(world, seed=self.seed)
            for line in run_speed_bench(*pairs, self.weights, speed_config).lines():
                print(line)
