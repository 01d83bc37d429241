"""Commands on the in-process simulator and its bus node: `demo`, `grid`, `handover`, `snapshot`,
`sim`, `urdf`. Each is its options as a frozen dataclass (help lines: the field docstrings;
ranges: `__post_init__`) whose `run` calls the job's module."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from houston.control.methods import WeightSet
from houston.core.bench import SIDES, arm_on_side
from houston.core.errors import HoustonError
from houston.core.urdf import psm_urdf
from houston.server.bus.node_config import NodeConfig
from houston.server.bus.zenoh_session import DEFAULT_ENDPOINT, node_bus
from houston.server.cli.options import (
    BenchFile,
    CameraScale,
    ConfigId,
    LookOption,
    MethodName,
    NeedleId,
    Scene,
    Seed,
    at_least,
    check_cable_scale,
    check_camera_scale,
    check_endpoint,
    check_scene,
    output_file,
    output_folder,
    sim_world,
)
from houston.sim.look import Look

__all__ = ["Demo", "Grid", "Handover", "Sim", "Snapshot", "Urdf"]

Side = Literal[SIDES]  # type: ignore[valid-type]  # built from the bench's sides


@dataclass(frozen=True)
class Demo:
    """Run one full HOUSTON handover headless in the simulator (stereo perception, presentation,
    learned grasp correction), print each phase event as it happens and a summary of what it
    did. `houston grid` is the open-loop calibration check."""

    scene: Annotated[Scene, tyro.conf.arg(name="")] = field(default_factory=Scene)
    bench: BenchFile = None
    look: LookOption = field(default_factory=Look)

    def run(self) -> None:
        from houston.server.eval.live_demo import run_demo

        since = time.perf_counter()
        s = self.scene
        world = sim_world(self.bench, look=self.look)
        run_demo(world, s.config, s.giver, s.needle, s.seed, _say, since)


def _say(line: str) -> None:
    print(line, flush=True)


@dataclass(frozen=True)
class Grid:
    """Open-loop handover in all 28 configurations, both directions; prints success."""

    needle: NeedleId = 1
    seed: Seed = 0
    cable_scale: float = 1.0
    """factor on the simulated cable-driven error, >= 0 (0: none)"""
    bench: BenchFile = None

    def __post_init__(self) -> None:
        check_scene(needle=self.needle, seed=self.seed)
        check_cable_scale(self.cable_scale)

    def run(self) -> None:
        from houston.server.datasets.open_loop_handover import format_grid, open_loop_grid
        from houston.sim.rig import sim_rig

        world = sim_world(self.bench, self.cable_scale)
        for line in format_grid(open_loop_grid(sim_rig(world), needle_id=self.needle, seed=self.seed)):
            print(line)


@dataclass(frozen=True)
class Handover:
    """Run handovers headless in the simulator from perception and print the scored outcome.
    Methods: see `houston.control.methods.METHODS` (houston: learned x/y grasp correction)."""

    config: ConfigId = 0
    from_: Annotated[Side, tyro.conf.arg(name="from")] = "left"
    """the giving arm, left (PSM1) or right (PSM2)"""
    needle: NeedleId = 1
    method: MethodName = "houston"
    """the method, a name of the methods registry"""
    seed: Seed = 0
    repeat: int = 1
    """handovers in the trial, >= 1"""
    json: bool = False
    """print the outcome as one JSON object"""
    bench: BenchFile = None
    look: LookOption = field(default_factory=Look)
    weights: Annotated[WeightSet, tyro.conf.arg(name="")] = field(default_factory=WeightSet)

    def __post_init__(self) -> None:
        at_least("repeat", self.repeat, 1)
        check_scene(self.config, self.needle, self.seed)

    def run(self) -> None:
        from houston.server.eval.trial import run_trial

        giver = arm_on_side(self.from_)
        world = sim_world(self.bench, look=self.look)
        outcome = run_trial(
            world, self.config, giver, self.method, self.needle, self.seed, self.repeat, weights=self.weights
        )
        if self.json:
            print(json.dumps(outcome.to_json()))
            return
        for line in outcome.events:
            print(line)
        failed = f"FAILURE (mode {outcome.failure_mode}, in {outcome.failure_phase})"
        print(
            f"{'SUCCESS' if outcome.success else failed}: {outcome.handovers} handover(s), "
            f"{outcome.sim_s_per_handover:.1f} simulated s per handover, "
            f"perceived success {outcome.perceived_success}"
        )


@dataclass(frozen=True)
class Snapshot:
    """Render one camera of the bench to a PNG, after the giver presents the needle; `--stereo`
    writes the rectified stereo pair into the folder OUT instead (left.png, right.png, left.yaml,
    right.yaml, gripper.json with the gripper's encoder position and the needle's truth, and the
    true needle masks), the input of `houston estimate --dir OUT`; `--stereo --count N` writes N
    of them into OUT/pair_0000, ... (the arms giving in turn, each configuration in turn, the
    seed counting up; resumes), the input of `houston label masks --pairs OUT`."""

    out: Path
    """file path of the PNG to write; with --stereo: the folder to write the pair into (made if new)"""
    stereo: bool = False
    """write the stereo pair, its camera_info YAMLs and gripper.json into the folder OUT"""
    camera: Literal["stereo_left", "stereo_right", "overhead"] | None = None
    """the camera, stereo_left, stereo_right or overhead (not with --stereo); none: stereo_left"""
    scene: Annotated[Scene, tyro.conf.arg(name="")] = field(default_factory=Scene)
    present: bool = True
    """present the needle first; --no-present: the start pose"""
    count: int | None = None
    """with --stereo: how many snapshots to write into OUT/pair_0000, ..., >= 1; none: one, into OUT"""
    camera_scale: CameraScale = 1.0
    bench: BenchFile = None
    look: LookOption = field(default_factory=Look)

    def __post_init__(self) -> None:
        if self.count is not None:
            if not self.stereo:
                raise HoustonError("--count takes --stereo: it writes that many stereo snapshots")
            at_least("count", self.count, 1)
        if self.stereo and self.camera is not None:
            raise HoustonError(
                "--camera names one camera; --stereo writes both stereo cameras: give one of them"
            )
        if self.stereo:
            output_folder("out", self.out)
        else:
            output_file("out", self.out)
        check_camera_scale(self.camera_scale)

    def run(self) -> None:
        from houston.server.datasets.snapshot import (
            render_snapshot,
            render_stereo_snapshot,
            render_stereo_snapshots,
        )

        world = sim_world(self.bench, camera_scale=self.camera_scale, look=self.look)
        s = self.scene
        scene = (s.config, s.giver, s.needle, self.present, s.seed)
        if self.count is not None:
            folders = render_stereo_snapshots(world, self.out, self.count, s.needle, self.present, s.seed)
            print(f"wrote {len(folders)} stereo snapshots into {self.out}")
            return
        if self.stereo:
            written = render_stereo_snapshot(world, self.out, *scene)
            print(f"wrote {self.out}: {', '.join(path.name for path in written)}")
            return
        render_snapshot(world, self.out, self.camera or "stereo_left", *scene)
        print(f"wrote {self.out}")


@dataclass(frozen=True)
class Sim:
    """Run the simulator as a bus node (dVRK CRTK topics, ROS 2 CDR over zenoh) until Ctrl-C."""

    listen: str = DEFAULT_ENDPOINT
    """endpoint the node listens on, tcp/HOST:PORT"""
    connect: tuple[str, ...] = ()
    """further endpoints to connect to, tcp/HOST:PORT each"""
    node: Annotated[NodeConfig, tyro.conf.arg(name="")] = field(default_factory=NodeConfig)
    camera_scale: CameraScale = 1.0
    scene: Annotated[Scene, tyro.conf.arg(name="")] = field(default_factory=Scene)
    bench: BenchFile = None
    look: LookOption = field(default_factory=Look)

    def __post_init__(self) -> None:
        for option, endpoint in (("listen", self.listen), *(("connect", c) for c in self.connect)):
            check_endpoint(option, endpoint)
        check_camera_scale(self.camera_scale)

    def run(self) -> None:
        from houston.server.bus.sim_node import serve_forever

        world = sim_world(self.bench, camera_scale=self.camera_scale, look=self.look)
        s = self.scene
        world.reset(s.config, needle_id=s.needle, seed=s.seed, giver=s.giver)
        serve_forever(world, node_bus(self.listen, self.connect), self.node)


@dataclass(frozen=True)
class Urdf:
    """Write the PSM URDF generated from the DH table."""

    out: Path
    """file path of the URDF to write"""

    def __post_init__(self) -> None:
        output_file("out", self.out)

    def run(self) -> None:
        try:
            self.out.write_text(psm_urdf())
        except OSError as exc:
            raise HoustonError(f"--out {self.out}: cannot write it ({exc.strerror or exc})") from None
        print(f"wrote {self.out}")
