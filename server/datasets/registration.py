"""The arm-to-camera registration as a session on the in-process simulator (what `houston
calibrate` runs): each arm in turn holds the calibration plate, visits the planned poses and
is fitted; the result's lines (residuals per pose and in total, the change against the bench
file in use, the error against the simulator's truth), the new bench file's text and the dVRK
`base_frame` blocks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from houston.control.calibrate import CalibrationConfig, CalibrationRun, bench_bases_from_fits, calibrate_arm
from houston.core.bench import DEFAULT_BENCH_FILE, load_bench_config
from houston.core.bench_poses import dvrk_base_frame, with_poses
from houston.core.calibration_target import CharucoTarget
from houston.core.errors import ConfigError
from houston.core.transforms import inv_T, make_T, rotation_angle
from houston.sim.cable_error import CableErrorConfig
from houston.sim.calib_plate import nominal_T_tool_target
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld

__all__ = ["Registration", "register_in_simulator"]

CAMERA = "stereo_left"  # the stereo pair's pose is its left camera's
# Where the needle is put while the arms calibrate: a table corner, out of the plate's way.
_NEEDLE_AWAY_M = np.array([0.2, 0.2, 0.002])


def _off(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """How far T_b is from T_a: mm and deg."""
    d = inv_T(T_a) @ T_b
    return 1e3 * float(np.linalg.norm(d[:3, 3])), float(np.degrees(rotation_angle(np.eye(3), d[:3, :3])))


@dataclass(frozen=True)
class Registration:
    """Per arm: the run, its base in the camera before (the bench file) and after, and (the
    simulator) the truth; the new bench file's text and the dVRK blocks."""

    runs: dict[str, CalibrationRun]
    before: dict[str, np.ndarray]
    after: dict[str, np.ndarray]
    truth: dict[str, np.ndarray]
    bench_text: str
    dvrk_blocks: dict[str, object]

    @property
    def rms_mm(self) -> dict[str, float]:
        return {arm: 1e3 * run.fit.rms_m for arm, run in self.runs.items()}

    def lines(self) -> list[str]:
        out = []
        for arm, run in self.runs.items():
            fit = run.fit
            k = 0
            for i, seen in enumerate(run.observations):
                if seen is None:
                    out.append(f"{arm} pose {i + 1}: the plate not seen (fewer corners than --min-corners)")
                    continue
                kept = "" if k in fit.kept else "  (dropped: an outlier)"
                out.append(
                    f"{arm} pose {i + 1}: {len(seen.corner_ids)} corners, residual "
                    f"{1e3 * fit.pose_rms_m[k]:.2f} mm, {np.degrees(fit.pose_rotation_rad[k]):.2f} deg{kept}"
                )
                k += 1
            mm, deg = _off(self.before[arm], self.after[arm])
            out.append(
                f"{arm}: {len(fit.kept)} poses kept, RMS corner residual {1e3 * fit.rms_m:.2f} mm; "
                f"the base moved {mm:.2f} mm, {deg:.3f} deg from the bench file's"
            )
            if arm in self.truth:
                mm, deg = _off(self.truth[arm], self.after[arm])
                was_mm, was_deg = _off(self.truth[arm], self.before[arm])
                out.append(
                    f"{arm}: against the simulator's truth {mm:.2f} mm, {deg:.3f} deg "
                    f"(the bench file: {was_mm:.2f} mm, {was_deg:.3f} deg)"
                )
        return out


def register_in_simulator(
    arms: Sequence[str],
    bench: Path | None,
    sim_bench: Path | None,
    cable_scale: float,
    cfg: CalibrationConfig,
    say: Callable[[str], None] = lambda _: None,
) -> Registration:
    """Register `arms` to the stereo camera in a simulator of `sim_bench` (none: the shipped
    bench) with the cable error scaled by `cable_scale`, planning from the bench file `bench`
    (none: the shipped one), whose text the new bench file carries over."""
    in_use = load_bench_config(bench)
    text = (
        resources.files("houston.core").joinpath(DEFAULT_BENCH_FILE).read_text()
        if bench is None
        else Path(bench).read_text()
    )
    world = SimWorld(load_bench_config(sim_bench), SimOptions(cable=CableErrorConfig().scaled(cable_scale)))
    world.reset(0)
    world.holders.clear()
    world.place_needle(make_T(p=_NEEDLE_AWAY_M))
    rig = sim_rig(world)
    target = CharucoTarget()
    X = nominal_T_tool_target(target)
    T_world_camera = in_use.stereo.T_world_camera
    runs, before, after, truth = {}, {}, {}, {}
    for arm in arms:
        if arm not in world.arms:
            raise ConfigError(f"calibrate: unknown arm {arm!r}")
        world.hold_plate(arm, target, X)
        guess = inv_T(T_world_camera) @ in_use.arm(arm).T_world_base
        centre = (inv_T(in_use.arm(arm).T_world_base) @ np.r_[in_use.world.workspace_center_m, 1.0])[:3]
        runs[arm] = calibrate_arm(
            rig, arm, target, guess, X, centre, cfg, lambda k, n, a=arm: say(f"{a}: pose {k} of {n}")
        )
        before[arm], after[arm] = guess, runs[arm].fit.T_camera_base
        truth[arm] = inv_T(world.cameras[CAMERA].T_world_camera) @ world.arms[arm].T_world_base
        arm_q = rig.arms[arm]
        arm_q.move_jp(world.arms[arm].home)
        arm_q.wait()
        world.release_plate()
    world.close()
    bases = bench_bases_from_fits(T_world_camera, after)
    return Registration(
        runs,
        before,
        after,
        truth,
        with_poses(text, bases, {}),
        {arm: dvrk_base_frame(T) for arm, T in after.items()},
    )
