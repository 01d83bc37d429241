"""Commands that make or read data: `datagen` (segmentation renders), `collect` (grasp
demonstrations) and `estimate` (the needle from stereo pairs on disk)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import tyro

from houston.control.demos import MAX_AFTER_HANDOVERS
from houston.control.methods import WeightSet
from houston.core.bench import ARM_NAMES
from houston.core.errors import HoustonError
from houston.perception.onnx_session import check_threads
from houston.server.cli.options import (
    ArmName,
    BenchFile,
    LookOption,
    Seed,
    at_least,
    output_folder,
    sim_world,
)
from houston.sim.datagen_config import DatagenConfig
from houston.sim.look import Look

if TYPE_CHECKING:
    from houston.sim.world import SimWorld

__all__ = ["Collect", "Datagen", "Estimate"]


@dataclass(frozen=True)
class Datagen:
    """Render the segmentation data (floating needles, in-gripper ones, empty grippers) into OUT; resumes."""

    out: Path
    """folder to write the three sets into (what is there already is kept)"""
    sets: Annotated[DatagenConfig, tyro.conf.arg(name="")] = field(default_factory=DatagenConfig)
    bench: BenchFile = None

    def __post_init__(self) -> None:
        output_folder("out", self.out)

    def run(self) -> None:
        from houston.server.datasets.segmentation_data import generate

        sizes = generate(self.out, self.sets, sim_world(self.bench))
        print(", ".join(f"{kind}: {n} pairs" for kind, n in sizes.items()) + f" in {self.out}")


@dataclass(frozen=True)
class Collect:
    """Collect grasp demonstrations in the simulator (automatic offsets from a correct grasp
    position) into OUT, with each of `--arms` receiving (one arm per process and folder runs
    them side by side); resumes."""

    out: Path
    """folder of the demonstration dataset (what is there already is kept)"""
    demos: int = 100
    """demonstrations per receiving arm, >= 1"""
    seed: Seed = 0
    bench: BenchFile = None
    arms: tuple[ArmName, ...] = ARM_NAMES
    """the receiving arms, one or both of PSM1 PSM2"""
    threads: int = 1
    """CPU threads for perception, 1..64 (1 lets collectors run side by side, one per core)"""
    look: LookOption = field(default_factory=Look)
    weights: Annotated[WeightSet, tyro.conf.arg(name="")] = field(default_factory=WeightSet)
    after_handovers: int = 0
    """0..5: start each demonstration after that many HOUSTON handovers, the needle held as a
    chain's grasps left it (K odd: the first from the receiver); 0: from a start configuration"""
    self_supervised: bool = False
    """on or off: the robot finds the wire with its own jaws and encoders and labels by it, no
    truth (the scorer's audit of the labels is printed after)"""

    def __post_init__(self) -> None:
        at_least("demos", self.demos, 1)
        if self.self_supervised and self.after_handovers:
            raise HoustonError(
                "--self-supervised starts from a start configuration: leave out --after-handovers"
            )
        if not 0 <= self.after_handovers <= MAX_AFTER_HANDOVERS:
            raise HoustonError(
                f"--after-handovers must be within 0..{MAX_AFTER_HANDOVERS}, got {self.after_handovers}"
            )
        at_least("seed", self.seed, 0)
        check_threads(self.threads)
        if not self.arms:
            raise HoustonError(f"--arms must name at least one of {' '.join(ARM_NAMES)}")
        output_folder("out", self.out)

    def run(self) -> None:
        from houston.perception.onnx_session import set_default_threads
        from houston.server.datasets.demonstrations import collect_demonstrations

        set_default_threads(self.threads)
        world = sim_world(self.bench, look=self.look)
        if self.self_supervised:
            self._self_supervised(world)
            return
        counts = collect_demonstrations(
            world,
            self.out,
            demos_per_arm=self.demos,
            seed=self.seed,
            receivers=self.arms,
            weights=self.weights,
            after_handovers=self.after_handovers,
        )
        print(
            ", ".join(f"{arm}: {n} labelled crops" for arm, n in sorted(counts.items())) + f" in {self.out}"
        )

    def _self_supervised(self, world: SimWorld) -> None:
        """The robot's own demonstrations on the in-process simulator, the scorer beside them."""
        from houston.server.datasets.label_audit import TruthScorer, audit_labels, format_audit
        from houston.server.datasets.self_demonstrations import collect_self_demonstrations
        from houston.sim.needle import needle_by_id
        from houston.sim.rig import sim_rig

        counts = collect_self_demonstrations(
            sim_rig(world),
            self.out,
            needle_by_id(1).radius_m,  # the needle's spec, as a lab knows its needle
            demos_per_arm=self.demos,
            seed=self.seed,
            receivers=self.arms,
            weights=self.weights,
            listener=TruthScorer(world, self.out),
        )
        print(
            ", ".join(f"{arm}: {n} self-labelled crops" for arm, n in sorted(counts.items()))
            + f" in {self.out}"
        )
        print("\n".join(format_audit(audit_labels(self.out))))


_PAIR_OPTIONS = ("left", "right", "left-info", "right-info")


@dataclass(frozen=True)
class Estimate:
    """Estimate the needle from a rectified stereo pair and ROS camera_info YAML files; prints
    centre, normal and tip in the left camera's optical frame (m). `--dir DIR` instead estimates
    every `houston snapshot --stereo` folder in DIR (DIR itself, or its subfolders in sorted
    order) in one process: one line per pair, its errors where its gripper.json holds the truth,
    and a summary; a pair that cannot be read is reported on its line, the others go on, and the
    exit status is then 2."""

    left: Path | None = None
    """file path of the rectified left image (PNG); not with --dir"""
    right: Path | None = None
    """file path of the rectified right image (PNG), the left one's size; not with --dir"""
    left_info: Path | None = None
    """file path of a ROS camera_info YAML of the left camera; not with --dir"""
    right_info: Path | None = None
    """file path of a ROS camera_info YAML of the right camera; not with --dir"""
    radius: float | None = None
    """needle radius in metres, 0.001..0.05; none: with --dir, each pair's gripper.json radius_m"""
    gripper: str | None = None
    """gripper in the left optical frame, X,Y,Z in m: search its windows, tip nearest it; none: none"""
    weights: Path | None = None
    """segmentation weights, .pt (its .onnx beside it) or .onnx; none: the shipped ones"""
    json: bool = False
    """print the result as one JSON object (--dir: one per pair, then the summary)"""
    dir_: Annotated[Path | None, tyro.conf.arg(name="dir")] = None
    """folder of one `houston snapshot --stereo` pair, or of subfolders each holding one"""
    full_frame: bool = False
    """segment whole frames even with a gripper position from --gripper or gripper.json"""

    def __post_init__(self) -> None:
        from houston.server.datasets.pair_estimates import check_radius, parse_point

        files = dict(
            zip(_PAIR_OPTIONS, (self.left, self.right, self.left_info, self.right_info), strict=True)
        )
        given = [f"--{option}" for option, path in files.items() if path is not None]
        if self.dir_ is not None:
            if given or self.gripper is not None:
                extra = ", ".join([*given, *(["--gripper"] if self.gripper is not None else [])])
                raise HoustonError(
                    f"--dir and {extra} are alternatives: --dir reads each pair's files and gripper.json "
                    "from its folder; give --dir or the four files"
                )
            if self.radius is not None:
                check_radius(self.radius)
            return
        if not given:
            raise HoustonError("give --dir DIR, or --left, --right, --left-info and --right-info")
        missing = [f"--{option}" for option, path in files.items() if path is None]
        if missing:
            raise HoustonError(
                f"--left, --right, --left-info and --right-info go together: missing {', '.join(missing)}"
            )
        if self.radius is None:
            raise HoustonError(
                "--radius (the needle radius in metres, 0.001..0.05) is required with --left/--right"
            )
        check_radius(self.radius)
        if self.gripper is not None:
            parse_point(self.gripper)

    def run(self) -> None:
        if self.dir_ is not None:
            self._folders(self.dir_)
            return
        from houston.server.datasets.pair_estimates import estimate_files, parse_point

        assert self.left and self.right and self.left_info and self.right_info and self.radius
        point = parse_point(self.gripper) if self.gripper is not None else None
        pair = (self.left, self.right, self.left_info, self.right_info)
        state = estimate_files(*pair, self.radius, point, self.weights, self.full_frame)
        if self.json:
            print(json.dumps(state.to_json()))
        elif state.found:
            print(f"needle found: centre {state.center} m, normal {state.normal}, tip {state.tip}")
            print(f"{state.inliers} inliers of {state.points} points, confidence {state.confidence:.2f}")
        else:
            print(f"no needle: {state.reason}")

    def _folders(self, folder: Path) -> None:
        """Every snapshot under `folder`, one line each, then the summary; HoustonError at the end
        where a pair could not be read."""
        from tqdm import tqdm

        from houston.perception.pair_folder import pair_folders
        from houston.server.datasets.pair_estimates import FolderSummary, estimate_pair_folder, make_estimator

        folders = pair_folders(folder)
        estimator = make_estimator(self.weights)
        results = []
        for pair in tqdm(folders, desc="estimate", unit="pair", disable=None):  # a bar on a terminal only
            result = estimate_pair_folder(pair, estimator, self.radius, self.full_frame)
            results.append(result)
            tqdm.write(json.dumps(result.to_json()) if self.json else result.line())
        summary = FolderSummary.of(results)
        print(json.dumps(summary.to_json()) if self.json else summary.line())
        if summary.unreadable:
            raise HoustonError(
                f"{summary.unreadable} of {summary.pairs} pairs not estimated: see their lines"
            )
