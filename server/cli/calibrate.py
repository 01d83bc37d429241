"""`houston calibrate`: where the arms are in the stereo camera's eyes, measured with the
calibration plate in their jaws, and the bench file that says so: on the in-process simulator, a
simulator node or a robot over the bus."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import tyro

from houston.control.calibrate import CAMERA_NAMES, CalibrationConfig, CameraName
from houston.core.bench import ARM_NAMES, load_bench_config, read_bench_text
from houston.core.calibration_target import CharucoTarget
from houston.core.errors import CalibrationError, HoustonError
from houston.core.joint_correction import correction_path_beside
from houston.core.records import write_atomically
from houston.perception.joint_fit import CorrectionFitConfig
from houston.server.cli.options import BenchFile, LookOption, check_cable_scale, check_endpoint, output_file
from houston.sim.look import Look

if TYPE_CHECKING:
    from houston.server.datasets.registration import Registration

__all__ = ["Calibrate"]


@dataclass(frozen=True)
class Calibrate:
    """Register arms to the stereo camera (or the overhead one, or both) on the simulator: each
    arm in turn takes the ChArUco plate in its jaws to `--poses` poses planned from the bench
    file in use (`--bench`), the camera finds its corners (the pair triangulates them), and the
    hand-eye fit gives the arm's base in the camera. Prints the residuals per pose and in total
    (mm, deg), the change against the bench file and (simulator) the error against the truth;
    writes OUT, the bench file with the arms' bases moved where the pair saw them and the
    overhead camera where it saw the arms (the rest carried over), and with `--dvrk-json` the
    same transforms as the dVRK's `base_frame` blocks. Each stereo registration's error on poses
    no fit saw (held out) is printed beside the bench file's, and OUT is not written when it is
    not better (unless `--write-worse`). With `--correction`, the arms visit the correction's
    plan (`--correction-poses`, each joint approached from a random side) and each gets a joint correction
    of the cable error too, chosen by held-out error, written beside OUT as
    NAME.correction.json (`core/joint_correction.py`) with the base fitted with it."""

    out: Path
    """file path of the new bench TOML to write"""
    arm: Literal["PSM1", "PSM2", "both"] = "both"
    """the arm to register: PSM1, PSM2 or both"""
    camera: Literal["stereo", "overhead", "all"] = "stereo"
    """the camera to register the arms to: stereo (the pair), overhead, or all"""
    bench: BenchFile = None
    sim_bench: Path | None = None
    """file path of the bench TOML the simulator truly is (its arms and cameras); none: the shipped one"""
    cable_scale: float = 1.0
    """factor on the simulated cable-driven error, >= 0 (0: none)"""
    max_rms_mm: float = 8.0
    """largest RMS corner residual a registration may keep, mm in 0.1..50"""
    look: LookOption = field(default_factory=Look)
    connect: str | None = None
    """endpoint of a simulator node or a robot's bridge, tcp/HOST:PORT; none: the in-process simulator"""
    robot: bool = False
    """--connect is a robot: no simulator services, the plate is in --arm's jaws already (one arm)"""
    dvrk_json: Path | None = None
    """file path of a JSON with each arm's dVRK `base_frame` block; none: not written"""
    correction: bool = False
    """fit a joint correction of the cable error too (stereo, on the correction's plan), written beside OUT"""
    correction_poses: int = 400
    """poses of the correction's plan, >= 20 (400: about ten minutes of a simulated arm, 1.5 s a pose)"""
    keep_bases: bool = False
    """with --correction: hold the arms' bases as the bench file says and fit the correction to them"""
    write_worse: bool = False
    """write OUT even when it is not better than the bench file on held-out poses"""
    fit: Annotated[CorrectionFitConfig, tyro.conf.arg(name="")] = field(default_factory=CorrectionFitConfig)
    plan: Annotated[CalibrationConfig, tyro.conf.arg(name="")] = field(default_factory=CalibrationConfig)
    target: Annotated[CharucoTarget, tyro.conf.arg(name="")] = field(default_factory=CharucoTarget)

    def __post_init__(self) -> None:
        check_cable_scale(self.cable_scale)
        if not 0.1 <= self.max_rms_mm <= 50:
            raise HoustonError(f"--max-rms-mm must be within 0.1..50, got {self.max_rms_mm}")
        output_file("out", self.out)
        if self.dvrk_json is not None:
            output_file("dvrk-json", self.dvrk_json)
        if self.connect is not None:
            check_endpoint("connect", self.connect)
        if self.correction_poses < 20:
            raise HoustonError(f"--correction-poses must be >= 20, got {self.correction_poses}")
        if self.keep_bases and not self.correction:
            raise HoustonError(
                "--keep-bases is for --correction (the correction fitted to the bench file's bases)"
            )
        if self.correction and self.camera == "overhead":
            raise HoustonError("--correction fits from the stereo pair; use --camera stereo or all")
        if self.robot and (self.connect is None or self.arm == "both"):
            raise HoustonError("--robot needs --connect and one --arm (the arm holding the plate)")
        for option, path in (("bench", self.bench), ("sim-bench", self.sim_bench)):
            if path is not None and not path.is_file():
                raise HoustonError(f"--{option} {path} does not exist")

    def run(self) -> None:
        arms = ARM_NAMES if self.arm == "both" else (self.arm,)
        cameras = CAMERA_NAMES if self.camera == "all" else (self.camera,)
        result = self._register(arms, cameras)
        for line in result.lines():
            print(line)
        worst = max(result.rms_mm.values())
        if worst > self.max_rms_mm:
            raise CalibrationError(
                f"RMS corner residual {worst:.2f} mm is above --max-rms-mm {self.max_rms_mm:g}; "
                f"{self.out} not written"
            )
        if result.worse and not self.write_worse:
            raise CalibrationError(
                f"{', '.join(result.worse)}: on poses no fit saw, the new file is not better than "
                f"the bench file in use; {self.out} not written (--write-worse writes it)"
            )
        write_atomically(self.out, result.bench_text)
        print(f"wrote {self.out}")
        if result.correction_text is not None:
            beside = correction_path_beside(self.out)
            write_atomically(beside, result.correction_text)
            print(f"wrote {beside}")
        if self.dvrk_json is not None:
            write_atomically(self.dvrk_json, json.dumps(result.dvrk_blocks, indent=2) + "\n")
            print(f"wrote {self.dvrk_json}")

    def _register(self, arms: tuple[str, ...], cameras: tuple[CameraName, ...]) -> Registration:
        from houston.control.calibrate import correction_plan, register_arms
        from houston.server.bus.local_rig import connect_bus_rig
        from houston.server.datasets.registration import register_in_simulator, registration_of

        plan = correction_plan(self.plan, self.correction_poses) if self.correction else self.plan
        fit = self.fit if self.correction else None
        if self.connect is None:
            return register_in_simulator(
                arms,
                self.bench,
                self.sim_bench,
                self.cable_scale,
                plan,
                print,
                cameras,
                self.look,
                self.target,
                fit,
                self.keep_bases,
            )
        bench = load_bench_config(self.bench)
        print(
            f"connecting to {'the robot' if self.robot else 'the simulator'} on {self.connect} ...",
            flush=True,
        )
        bus_rig = connect_bus_rig(self.connect, bench, simulator=not self.robot)
        try:
            runs = register_arms(bus_rig.rig, arms, cameras, bench, self.target, plan, print)
        finally:
            bus_rig.close(timeout_s=1.0)
        return registration_of(
            runs, bench, read_bench_text(self.bench), None, self.target, fit, None, self.keep_bases
        )
