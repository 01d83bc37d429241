"""The arm-to-camera registration as a session on the in-process simulator (what `houston
calibrate` runs): each arm in turn holds the calibration plate, visits the planned poses and
is fitted; the result's lines (residuals per pose and in total, the change against the bench
file in use, the held-out error of the bench file, the new one and its joint correction, the
error against the simulator's truth), the new bench file's text, the correction's and the dVRK
`base_frame` blocks."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from houston.control.calibrate import (
    CalibrationConfig,
    CalibrationRun,
    CameraName,
    bench_bases_from_fits,
    register_arms,
)
from houston.core.bench import BenchConfig, load_bench_config, read_bench_text
from houston.core.bench_poses import dvrk_base_frame, with_poses
from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.joint_correction import ArmCorrection, JointCorrections
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, make_T, rotation_angle
from houston.perception.hand_eye import base_in_camera
from houston.perception.joint_fit import (
    CorrectionFitConfig,
    HeldOut,
    choose_correction,
    registration_fit,
    registration_held_out,
)
from houston.sim.cable_error import CableErrorConfig
from houston.sim.look import Look
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

__all__ = ["HeldOutReport", "Registration", "register_in_simulator", "registration_of"]

# The simulator's camera whose pose a registered camera's is (the stereo pair's: its left one's).
SIM_CAMERA = {"stereo": "stereo_left", "overhead": "overhead"}
# The sign test's bound for "better on held-out poses": at 15 poses, 11 of them nearer.
BETTER_P = 0.1
# Where the needle is put while the arms calibrate: a table corner, out of the plate's way.
_NEEDLE_AWAY_M = np.array([0.2, 0.2, 0.002])


def sign_test_p(successes: int, n: int) -> float:
    """The chance of at least `successes` of `n` fair coin tosses coming up heads."""
    return sum(math.comb(n, k) for k in range(successes, n + 1)) / 2**n


def _off(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """How far T_b is from T_a: mm and deg."""
    d = inv_T(T_a) @ T_b
    return 1e3 * float(np.linalg.norm(d[:3, 3])), float(np.degrees(rotation_angle(np.eye(3), d[:3, :3])))


@dataclass(frozen=True)
class HeldOutReport:
    """One stereo registration's held-out error (`perception.joint_fit`): each pose seen by the
    fit that did not see it, with the bench file's base, with the base refitted (the new file
    without a correction) and with the correction (None when none was fitted, with its degree
    and ridge); `R_world_camera` (3, 3) turns the errors to the world's axes."""

    bench: HeldOut
    refitted: HeldOut
    corrected: HeldOut | None
    degree: int | None
    ridge: float | None
    R_world_camera: np.ndarray

    @property
    def written(self) -> HeldOut:
        """What the new files hold: the correction where there is one, else the refitted base."""
        return self.corrected if self.corrected is not None else self.refitted

    @property
    def nearer(self) -> int:
        """On how many held-out poses the new files put the plate nearer than the bench file."""
        new = np.linalg.norm(self.written.errors_m, axis=1)
        old = np.linalg.norm(self.bench.errors_m, axis=1)
        return int(np.sum(new < old))

    @property
    def better(self) -> bool:
        """Whether the new files put the plate nearer where the camera sees it than the bench file
        does, on poses no fit saw: at the median pose, and on so many more poses than not that
        chance would give as many under `BETTER_P` (a one-sided sign test): a few poses cannot
        tell a millimetre apart in the cable error's few."""
        n = len(self.written.errors_m)
        return self.written.median_mm < self.bench.median_mm and sign_test_p(self.nearer, n) <= BETTER_P

    def axes_mm(self, held: HeldOut) -> np.ndarray:
        """The median error (3,) along the world's x, y and z, mm."""
        return 1e3 * np.median(np.abs(held.errors_m @ self.R_world_camera.T), axis=0)

    def summary_mm(self) -> dict[str, float]:
        """What the correction file records of it: the median, p90 and per-axis medians of the
        written fit's held-out error, and the bench file's median, mm."""
        norms = 1e3 * np.linalg.norm(self.written.errors_m, axis=1)
        x, y, z = self.axes_mm(self.written)
        return {
            "median": float(np.median(norms)),
            "p90": float(np.percentile(norms, 90)),
            "x": float(x),
            "y": float(y),
            "z": float(z),
            "bench_file_median": self.bench.median_mm,
        }

    def lines(self, key: str, truth_T_camera_tool: np.ndarray | None) -> list[str]:
        def p90(held: HeldOut) -> float:
            return float(np.percentile(1e3 * np.linalg.norm(held.errors_m, axis=1), 90))

        fits = [("the bench file's base", self.bench), ("the base refitted", self.refitted)]
        if self.corrected is not None:
            fits.append((f"the correction (degree {self.degree}, ridge {self.ridge:g})", self.corrected))
        said = ", ".join(f"{h.median_mm:.2f} mm (p90 {p90(h):.2f}) with {name}" for name, h in fits)
        x, y, z = self.axes_mm(self.written)
        out = [
            f"{key}: held out (each pose fitted without it), the plate's centre off by {said}; "
            f"the new file's along world x / y / z: {x:.2f} / {y:.2f} / {z:.2f} mm (medians)"
        ]
        if truth_T_camera_tool is not None:
            grips = [
                1e3
                * np.linalg.norm(
                    [
                        LND_JAW.grip_point(a) - LND_JAW.grip_point(b)
                        for a, b in zip(h.T_camera_tool, truth_T_camera_tool, strict=True)
                    ],
                    axis=1,
                )
                for _, h in fits
            ]
            medians = " / ".join(f"{np.median(g):.2f}" for g in grips)
            tails = " / ".join(f"{np.percentile(g, 90):.2f}" for g in grips)
            names = " / ".join(name for name, _ in fits)
            out.append(
                f"{key}: against the simulator's truth, the jaws' grip point on the same poses: median "
                f"{medians} mm, p90 {tails} mm ({names})"
            )
        verdict = "better than" if self.better else "NOT better than"
        n = len(self.written.errors_m)
        out.append(
            f"{key}: the new file is {verdict} the bench file on poses no fit saw "
            f"({self.written.median_mm:.2f} against {self.bench.median_mm:.2f} mm; nearer at "
            f"{self.nearer} of {n} poses, sign test p = {sign_test_p(self.nearer, n):.3f}, "
            f"better needs <= {BETTER_P:g})"
        )
        return out


@dataclass(frozen=True)
class Registration:
    """Per camera and arm (keys `CAMERA/ARM`): the run, the arm's base in the camera before (the
    bench file) and after, and (the simulator) the truth; the new bench file's text and the dVRK
    blocks."""

    runs: dict[str, CalibrationRun]
    before: dict[str, np.ndarray]
    after: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    bench_text: str
    dvrk_blocks: dict[str, object]
    held_out: dict[str, HeldOutReport] = field(default_factory=dict)
    corrections: dict[str, ArmCorrection] = field(default_factory=dict)
    truth_T_camera_tool: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def correction_text(self) -> str | None:
        """The joint correction file's text (`core.joint_correction`), None without one."""
        return JointCorrections(self.corrections).to_text() if self.corrections else None

    @property
    def worse(self) -> list[str]:
        """The registrations whose new file is not better than the bench file on held-out poses."""
        return [key for key, report in self.held_out.items() if not report.better]

    @property
    def rms_mm(self) -> dict[str, float]:
        return {key: 1e3 * run.fit.rms_m for key, run in self.runs.items()}

    def lines(self) -> list[str]:
        out = []
        for key, run in self.runs.items():
            fit = run.fit
            k = 0
            for i, seen in enumerate(run.observations):
                if seen is None:
                    out.append(f"{key} pose {i + 1}: the plate not seen (fewer corners than --min-corners)")
                    continue
                kept = "" if k in fit.kept else "  (dropped: an outlier)"
                out.append(
                    f"{key} pose {i + 1}: {len(seen.corner_ids)} corners, residual "
                    f"{1e3 * fit.pose_rms_m[k]:.2f} mm, {np.degrees(fit.pose_rotation_rad[k]):.2f} deg{kept}"
                )
                k += 1
            mm, deg = _off(self.before[key], self.after[key])
            out.append(
                f"{key}: {len(fit.kept)} poses kept, RMS corner residual {1e3 * fit.rms_m:.2f} mm; "
                f"the base moved {mm:.2f} mm, {deg:.3f} deg from the bench file's"
            )
            if key in self.truth:
                mm, deg = _off(self.truth[key], self.after[key])
                was_mm, was_deg = _off(self.truth[key], self.before[key])
                out.append(
                    f"{key}: against the simulator's truth {mm:.2f} mm, {deg:.3f} deg "
                    f"(the bench file: {was_mm:.2f} mm, {was_deg:.3f} deg)"
                )
            if key in self.held_out:
                out += self.held_out[key].lines(key, self.truth_T_camera_tool.get(key))
        return out


def _mean_pose(poses: Sequence[np.ndarray]) -> np.ndarray:
    """The mean of nearby poses (4, 4) each: positions averaged, rotations averaged and brought
    back onto SO(3)."""
    U, _, Vt = np.linalg.svd(np.mean([T[:3, :3] for T in poses], axis=0))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return make_T(R, np.mean([T[:3, 3] for T in poses], axis=0))


def registration_of(
    runs: dict[str, tuple[np.ndarray, CalibrationRun]],
    bench: BenchConfig,
    text: str,
    truth: dict[str, np.ndarray] | None = None,
    target: CharucoTarget | None = None,
    fit: CorrectionFitConfig | None = None,
    truth_T_camera_tool: dict[str, np.ndarray] | None = None,
    keep_bases: bool = False,
) -> Registration:
    """The registration that runs (`control.calibrate.register_arms`) give, with the new bench
    file: `text` (the bench file `bench` in use) with the arms' bases moved where the stereo pair
    saw them (the pair kept where the file puts it) and the overhead camera where it saw the
    arms; with `fit`, each stereo arm's joint correction chosen by held-out error
    (`perception.joint_fit.choose_correction`) and its base the one fitted with it (or, with
    `keep_bases`, the bench file's, held: the correction for a bench file as it is). Each stereo
    registration's held-out error beside the bench file's; `truth` (the simulator's, keys as
    `runs`) for the error lines, `truth_T_camera_tool` (the tool's true pose in the camera at
    each pose that showed the plate) for the held-out ones."""
    target = target or CharucoTarget()
    kinematics = PsmKinematics()
    before = {key: guess for key, (guess, _) in runs.items()}
    after = {key: run.fit.T_camera_base for key, (_, run) in runs.items()}
    held_out: dict[str, HeldOutReport] = {}
    corrections: dict[str, ArmCorrection] = {}
    R_world_camera = bench.stereo.T_world_camera[:3, :3]
    for key, (guess, run) in runs.items():
        poses = run.joint_poses()
        if not key.startswith("stereo/") or len(poses) < 2:
            continue
        grip = nominal_T_tool_target(target)
        if fit is None:
            folds = CorrectionFitConfig().correction_folds
            refitted, held = registration_held_out(
                poses, target.corners_target_m, kinematics, guess, grip, folds, 0
            )
            held_out[key] = HeldOutReport(held, refitted, None, None, None, R_world_camera)
            after[key] = registration_fit(poses, target.corners_target_m, kinematics, guess, grip)
            continue
        choice = choose_correction(
            poses, target.corners_target_m, kinematics, guess, grip, fit, not keep_bases
        )
        report = HeldOutReport(
            choice.bench, choice.uncorrected, choice.corrected, choice.degree, choice.ridge, R_world_camera
        )
        held_out[key] = report
        after[key] = choice.fit.T_camera_base
        corrections[key.split("/")[1]] = choice.fit.correction(
            bench.stereo.T_world_camera, report.summary_mm()
        )
    arms = sorted({key.split("/")[1] for key in runs})
    stereo_arms = [a for a in arms if f"stereo/{a}" in runs]
    bases = {a: bench.arm(a).T_world_base for a in arms}
    bases |= bench_bases_from_fits(
        bench.stereo.T_world_camera, {a: after[f"stereo/{a}"] for a in stereo_arms}
    )
    moved = {}
    overhead_arms = [a for a in arms if f"overhead/{a}" in runs]
    if overhead_arms:
        moved["overhead"] = _mean_pose([bases[a] @ inv_T(after[f"overhead/{a}"]) for a in overhead_arms])
    return Registration(
        {key: run for key, (_, run) in runs.items()},
        before,
        after,
        truth or {},
        with_poses(text, {a: bases[a] for a in stereo_arms}, moved),
        {key: dvrk_base_frame(T) for key, T in after.items()},
        held_out,
        corrections,
        truth_T_camera_tool or {},
    )


def register_in_simulator(
    arms: Sequence[str],
    bench: Path | None,
    sim_bench: Path | None,
    cable_scale: float,
    cfg: CalibrationConfig,
    say: Callable[[str], None] = lambda _: None,
    cameras: Sequence[CameraName] = ("stereo",),
    look: Look | None = None,
    target: CharucoTarget | None = None,
    fit: CorrectionFitConfig | None = None,
    keep_bases: bool = False,
) -> Registration:
    """Register `arms` to `cameras` (stereo, overhead) in a simulator of `sim_bench` (none: the
    shipped bench) with the cable error scaled by `cable_scale`, its cameras drawn in `look`
    (none: pybullet's), the arms holding `target` (none: the shipped plate), planning from the
    bench file `bench` (none: the shipped one), whose text the new bench file carries over; with
    `fit`, the stereo arms' joint corrections too (`registration_of`). The scorer reads the
    tool's true pose in the true camera at each look."""
    in_use = load_bench_config(bench)
    options = SimOptions(cable=CableErrorConfig().scaled(cable_scale), look=look or Look())
    world = SimWorld(load_bench_config(sim_bench), options)
    try:
        world.reset(0)
        world.holders.clear()
        world.place_needle(make_T(p=_NEEDLE_AWAY_M))
        target = target or CharucoTarget()
        tools: dict[str, list[np.ndarray]] = {}

        def after_pose(key: str) -> None:
            camera, arm = key.split("/")
            T_world_camera = world.cameras[SIM_CAMERA[camera]].T_world_camera
            tools.setdefault(key, []).append(inv_T(T_world_camera) @ world.T_world_tool_true(arm))

        runs = register_arms(sim_rig(world), arms, cameras, in_use, target, cfg, say, after_pose=after_pose)
        truth = {
            key: base_in_camera(
                world.cameras[SIM_CAMERA[key.split("/")[0]]].T_world_camera,
                world.arms[key.split("/")[1]].T_world_base,
            )
            for key in runs
        }
    finally:
        world.close()
    seen = {
        key: np.array([T for T, o in zip(tools[key], run.observations, strict=True) if o is not None])
        for key, (_, run) in runs.items()
    }
    return registration_of(runs, in_use, read_bench_text(bench), truth, target, fit, seen, keep_bases)
