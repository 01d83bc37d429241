"""`houston bench registration`: is a bench file `houston calibrate` writes closer to the truth
than the one it was given? Bench files wrong in ways drawn at random (each arm's base and the
stereo camera's pose moved 1-8 mm and turned 0.5-4 deg), each registered in the simulator (the
cable error on) as a new user would (`houston calibrate --bench FILE`); for each, whether the
command wrote a file, and how far the file given and the file written put the jaws from the
truth over the poses that showed the plate: the median distance between the grip point where
each file's base in the camera and the encoders put it and where it really was (the tool's true
pose in the true camera). That is the truth the controller acts on. Beside it the mount's own
(the base alone against the true base, at the same joints), which no registration from the
encoders recovers under the cable error (its mean is a turned base, docs/calibration.md). The
promise (issue 41), on the jaws: every file written is closer than the one given, or nothing is
written, with the reason."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from houston.control.calibrate import CalibrationConfig
from houston.core.bench import ARM_NAMES, load_bench_config, read_bench_text
from houston.core.bench_poses import with_poses
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.core.transforms import make_T, so3_exp
from houston.server.bench.target import Target
from houston.server.datasets.registration import Registration, register_in_simulator

__all__ = ["FileOutcome", "RegistrationBench", "bench_registration", "wrong_bench_text"]

# How wrong each drawn bench file is: a shift of 1-8 mm and a turn of 0.5-4 deg, each pose its own.
SHIFT_MM = (1.0, 8.0)
TURN_DEG = (0.5, 4.0)


def _moved(T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """T shifted and turned by amounts drawn in `SHIFT_MM` and `TURN_DEG`, in random directions."""
    shift, turn = rng.normal(size=3), rng.normal(size=3)
    shift *= 1e-3 * rng.uniform(*SHIFT_MM) / np.linalg.norm(shift)
    turn *= np.radians(rng.uniform(*TURN_DEG)) / np.linalg.norm(turn)
    return make_T(so3_exp(turn), shift) @ T


def wrong_bench_text(seed: int) -> str:
    """The shipped bench file with both arms' bases and the stereo camera's pose moved at random
    (`seed`)."""
    shipped = load_bench_config()
    rng = np.random.default_rng([seed, 41])
    bases = {arm: _moved(shipped.arm(arm).T_world_base, rng) for arm in ARM_NAMES}
    return with_poses(read_bench_text(), bases, {"stereo": _moved(shipped.stereo.T_world_camera, rng)})


@dataclass(frozen=True)
class FileOutcome:
    """One drawn bench file: whether the registration would write (no arm's file worse on held-out
    poses), and per arm the jaws' median distance from the truth with the file given and with the
    file written, and the mount's (mm)."""

    seed: int
    written: bool
    given_mm: dict[str, float]
    new_mm: dict[str, float]
    mount_given_mm: dict[str, float]
    mount_new_mm: dict[str, float]

    @property
    def kept_promise(self) -> bool:
        """Written and closer for every arm, or not written."""
        return not self.written or all(self.new_mm[a] < self.given_mm[a] for a in self.given_mm)

    def line(self) -> str:
        arms = ", ".join(f"{a} {self.given_mm[a]:.2f} -> {self.new_mm[a]:.2f} mm" for a in self.given_mm)
        mounts = ", ".join(
            f"{a} {self.mount_given_mm[a]:.2f} -> {self.mount_new_mm[a]:.2f}" for a in self.given_mm
        )
        verdict = "written" if self.written else "not written (no better on held-out poses)"
        return f"file {self.seed}: {verdict}; the jaws from the truth: {arms} (the mount: {mounts})"


def _errors_mm(registration: Registration, key: str, T_camera_base: np.ndarray) -> tuple[float, float]:
    """With the base in the camera `T_camera_base`, at the poses of `key` that showed the plate:
    the median distance (mm) of the grip point from where it really was, and of the tool from
    where the true base puts it at the same encoder joints (the mount alone)."""
    kinematics = PsmKinematics()
    joints = [p.q_encoder for p in registration.runs[key].joint_poses()]
    real = registration.truth_T_camera_tool[key]
    mount = registration.truth[key]
    jaws = [
        np.linalg.norm(LND_JAW.grip_point(T_camera_base @ kinematics.forward(q)) - LND_JAW.grip_point(T))
        for q, T in zip(joints, real, strict=True)
    ]
    mounts = [
        np.linalg.norm(
            (T_camera_base @ kinematics.forward(q))[:3, 3] - (mount @ kinematics.forward(q))[:3, 3]
        )
        for q in joints
    ]
    return 1e3 * float(np.median(jaws)), 1e3 * float(np.median(mounts))


@dataclass(frozen=True)
class RegistrationBench:
    """The outcomes of every drawn bench file."""

    outcomes: tuple[FileOutcome, ...]

    def lines(self) -> list[str]:
        kept = sum(o.kept_promise for o in self.outcomes)
        n = len(self.outcomes)
        target = Target(
            "every file written puts the jaws closer to the truth than the file given, or none is written",
            f"{kept} of {n}",
            kept == n,
        )
        return [*(o.line() for o in self.outcomes), target.line()]


def bench_registration(
    files: int, poses: int, folder: Path, say: Callable[[str], None] = lambda _: None
) -> RegistrationBench:
    """Draw `files` wrong bench files (seeds 0..files-1) into `folder`, register both arms to the
    stereo pair from each with `poses` poses in the simulator (the cable error on)."""
    outcomes = []
    for seed in range(files):
        path = folder / f"wrong_{seed}.toml"
        path.write_text(wrong_bench_text(seed))
        result = register_in_simulator(ARM_NAMES, path, None, 1.0, CalibrationConfig(poses=poses))
        given = {a: _errors_mm(result, f"stereo/{a}", result.before[f"stereo/{a}"]) for a in ARM_NAMES}
        new = {a: _errors_mm(result, f"stereo/{a}", result.after[f"stereo/{a}"]) for a in ARM_NAMES}
        outcomes.append(
            FileOutcome(
                seed,
                not result.worse,
                {a: v[0] for a, v in given.items()},
                {a: v[0] for a, v in new.items()},
                {a: v[1] for a, v in given.items()},
                {a: v[1] for a, v in new.items()},
            )
        )
        say(outcomes[-1].line())
    return RegistrationBench(tuple(outcomes))
