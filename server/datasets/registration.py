"""The arm-to-camera registration as a session on the in-process simulator (what `houston
calibrate` runs): each arm in turn holds the calibration plate, visits the planned poses and
is fitted; the result's lines (residuals per pose and in total, the change against the bench
file in use, the error against the simulator's truth), the new bench file's text and the dVRK
`base_frame` blocks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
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
from houston.core.calibration_target import CharucoTarget
from houston.core.transforms import inv_T, make_T, rotation_angle
from houston.perception.hand_eye import base_in_camera
from houston.sim.cable_error import CableErrorConfig
from houston.sim.look import Look
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

__all__ = ["Registration", "register_in_simulator", "registration_of"]

# The simulator's camera whose pose a registered camera's is (the stereo pair's: its left one's).
SIM_CAMERA = {"stereo": "stereo_left", "overhead": "overhead"}
# Where the needle is put while the arms calibrate: a table corner, out of the plate's way.
_NEEDLE_AWAY_M = np.array([0.2, 0.2, 0.002])


def _off(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """How far T_b is from T_a: mm and deg."""
    d = inv_T(T_a) @ T_b
    return 1e3 * float(np.linalg.norm(d[:3, 3])), float(np.degrees(rotation_angle(np.eye(3), d[:3, :3])))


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
) -> Registration:
    """The registration that runs (`control.calibrate.register_arms`) give, with the new bench
    file: `text` (the bench file `bench` in use) with the arms' bases moved where the stereo pair
    saw them (the pair kept where the file puts it) and the overhead camera where it saw the
    arms; `truth` (the simulator's, keys as `runs`) for the error lines."""
    before = {key: guess for key, (guess, _) in runs.items()}
    after = {key: run.fit.T_camera_base for key, (_, run) in runs.items()}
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
) -> Registration:
    """Register `arms` to `cameras` (stereo, overhead) in a simulator of `sim_bench` (none: the
    shipped bench) with the cable error scaled by `cable_scale`, its cameras drawn in `look`
    (none: pybullet's), the arms holding `target` (none: the shipped plate), planning from the
    bench file `bench` (none: the shipped one), whose text the new bench file carries over."""
    in_use = load_bench_config(bench)
    options = SimOptions(cable=CableErrorConfig().scaled(cable_scale), look=look or Look())
    world = SimWorld(load_bench_config(sim_bench), options)
    try:
        world.reset(0)
        world.holders.clear()
        world.place_needle(make_T(p=_NEEDLE_AWAY_M))
        runs = register_arms(sim_rig(world), arms, cameras, in_use, target or CharucoTarget(), cfg, say)
        truth = {
            key: base_in_camera(
                world.cameras[SIM_CAMERA[key.split("/")[0]]].T_world_camera,
                world.arms[key.split("/")[1]].T_world_base,
            )
            for key in runs
        }
    finally:
        world.close()
    return registration_of(runs, in_use, read_bench_text(bench), truth)
