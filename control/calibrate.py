"""The arm-to-camera registration: the arm carries the calibration plate in its jaws to poses
spread over the workspace and the wrist's range, the stereo pair finds the plate's corners at
each, and the hand-eye fit (`perception.hand_eye`) gives the arm's base in the camera.

Poses are planned in the arm's base frame from the bench file in use (where it says the camera
is, to turn the plate's face toward it), each within the joint limits; the other arm stays where
it is. Only the encoders' forward kinematics and the camera's own frame enter the fit, so a bench
file several millimetres and degrees off still plans poses the camera sees.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.errors import CalibrationError, ConfigError, IKError, Stopped
from houston.core.psm import PsmKinematics
from houston.core.rig import Rig
from houston.core.transforms import inv_T, make_T, so3_exp
from houston.perception.calib_target import detect_target, stereo_target_points
from houston.perception.hand_eye import MIN_POSES, HandEyeFit, PoseObservation, base_in_camera, fit_hand_eye
from houston.perception.joint_fit import JointPose

__all__ = [
    "CAMERA_NAMES",
    "CalibrationConfig",
    "CalibrationRun",
    "CameraName",
    "bench_bases_from_fits",
    "calibrate_arm",
    "correction_plan",
    "observe_plate",
    "plan_calibration_poses",
    "register_arms",
]

STEREO = ("stereo_left", "stereo_right")
# The cameras an arm is registered to: the stereo pair (by its left camera) or the overhead one.
CameraName = Literal["stereo", "overhead"]
CAMERA_NAMES: tuple[CameraName, ...] = ("stereo", "overhead")
# Draws of a plate pose per pose wanted before the plan gives up (most draws IK reaches).
_DRAWS_PER_POSE = 20
# The approach's size per joint per radian of `approach_rad` (insertion: m per rad).
_APPROACH_SCALE = np.array([1.0, 1.0, 0.05, 1.0, 1.0, 1.0])
# The plan of a registration that fits the joint correction too (`houston calibrate --correction`):
# the plate's centre over a 10 cm cube, tilted up to 35 deg and turned up to 90 deg so the wrist's
# joints sweep their range, each joint approaching its pose from a random side 0.03 rad away
# (1.5 mm for insertion), beyond the outer joints' backlash bands (0.0012-0.008 rad).
CORRECTION_SPREAD_M = 0.05
CORRECTION_TILT_DEG = 35.0
CORRECTION_TURN_DEG = 90.0
CORRECTION_APPROACH_RAD = 0.03


@dataclass(frozen=True)
class CalibrationConfig:
    """How the registration visits the workspace: poses, the plate's tilt from facing the
    camera and its turn in its own plane, the half-size of the cube of plate positions, the
    joint-limit margin, the pause before each look, the corners a pose must show, the seed."""

    poses: int = 15
    """poses to visit, >= 6"""
    tilt_deg: float = 25.0
    """largest tilt of the plate away from facing the camera, deg in 0..40"""
    turn_deg: float = 30.0
    """largest turn of the plate in its own plane, deg in 0..90"""
    spread_m: float = 0.035
    """half-size of the cube the plate's centre is drawn in, around the workspace centre, m in 0.005..0.08"""
    limit_margin_rad: float = 0.05
    """margin kept from every joint limit, rad (m for insertion) in 0..0.3"""
    settle_s: float = 0.2
    """simulated or real seconds to wait at each pose before the cameras look, 0..5"""
    min_corners: int = 6
    """corners the pair must both see at a pose for it to count, 3..100"""
    approach_rad: float = 0.0
    """how far each joint starts from its pose, on a random side (backlash seen both ways), rad in 0..0.3"""
    seed: int = 0
    """random seed of the poses, an integer >= 0"""

    def __post_init__(self) -> None:
        checks = (
            ("poses", self.poses >= MIN_POSES),
            ("tilt-deg", 0 <= self.tilt_deg <= 40),
            ("turn-deg", 0 <= self.turn_deg <= 90),
            ("spread-m", 0.005 <= self.spread_m <= 0.08),
            ("limit-margin-rad", 0 <= self.limit_margin_rad <= 0.3),
            ("settle-s", 0 <= self.settle_s <= 5),
            ("min-corners", 3 <= self.min_corners <= 100),
            ("approach-rad", 0 <= self.approach_rad <= 0.3),
            ("seed", self.seed >= 0),
        )
        for name, ok in checks:
            if not ok:
                raise ConfigError(f"--{name} is out of range (see `houston calibrate --help`)")


@dataclass(frozen=True)
class CalibrationRun:
    """What a registration saw and fitted: the poses visited (joints (6,) each), what each
    showed (None: too few corners), the fit, and at each look the encoder joints (6,) and the
    direction each joint last moved (6,: -1, 0, +1)."""

    joints: tuple[np.ndarray, ...]
    observations: tuple[PoseObservation | None, ...]
    fit: HandEyeFit
    measured: tuple[np.ndarray, ...] = ()
    directions: tuple[np.ndarray, ...] = ()

    def joint_poses(self) -> list[JointPose]:
        """The poses that showed the plate, as the joint correction's fit takes them."""
        return [
            JointPose(q, d, seen)
            for q, d, seen in zip(self.measured, self.directions, self.observations, strict=True)
            if seen is not None
        ]


def correction_plan(cfg: CalibrationConfig, poses: int) -> CalibrationConfig:
    """`cfg` with `poses` poses and the joint correction's spread, tilt, turn and approach
    (`CORRECTION_*`); its seed, settle, corners and margin kept."""
    return replace(
        cfg,
        poses=poses,
        spread_m=CORRECTION_SPREAD_M,
        tilt_deg=CORRECTION_TILT_DEG,
        turn_deg=CORRECTION_TURN_DEG,
        approach_rad=CORRECTION_APPROACH_RAD,
    )


def plan_calibration_poses(
    cfg: CalibrationConfig,
    kinematics: PsmKinematics,
    target: CharucoTarget,
    T_camera_base: np.ndarray,
    T_tool_target: np.ndarray,
    centre_base_m: np.ndarray,
    q_seed: np.ndarray,
) -> list[np.ndarray]:
    """`cfg.poses` joint vectors (6,) within the limits (less the margin) that put the centre of
    `target`'s board in the cube around `centre_base_m` (3,) (base frame), its face toward the camera at
    `T_camera_base` (tilted and turned at random within the config's bounds); ConfigError if the
    arm reaches too few."""
    rng = np.random.default_rng(cfg.seed)
    camera_base = inv_T(T_camera_base)[:3, 3]
    middle = np.array([*target.size_m, 0.0]) / 2  # the board's centre in the target frame
    found: list[np.ndarray] = []
    for _ in range(cfg.poses * _DRAWS_PER_POSE):
        if len(found) == cfg.poses:
            break
        centre = centre_base_m + rng.uniform(-cfg.spread_m, cfg.spread_m, 3)
        away = centre - camera_base
        z = away / np.linalg.norm(away)  # the target's z: its printed face looks back at the camera
        x = np.cross(z, [0.0, 0.0, 1.0])  # so the board's y (the jaws' direction) points down, as they do
        x /= np.linalg.norm(x)
        facing = np.column_stack([x, np.cross(z, x), z])
        tilt = so3_exp(np.radians(cfg.tilt_deg) * _in_disc(rng))
        turn = so3_exp(np.array([0.0, 0.0, np.radians(rng.uniform(-cfg.turn_deg, cfg.turn_deg))]))
        R = facing @ tilt @ turn
        T_base_target = make_T(R, centre - R @ middle)
        try:
            q = kinematics.inverse(T_base_target @ inv_T(T_tool_target), q_seed)
        except IKError:
            continue
        if kinematics.within_limits(q, cfg.limit_margin_rad):
            found.append(q)
    if len(found) < cfg.poses:
        raise ConfigError(
            f"calibrate: the arm reaches {len(found)} of {cfg.poses} plate poses; "
            "lower --tilt-deg or --spread-m, or --poses"
        )
    return found


def _in_disc(rng: np.random.Generator) -> np.ndarray:
    """A rotation vector (3,) about an axis in the x-y plane, of size up to 1."""
    angle, size = rng.uniform(0, 2 * np.pi), np.sqrt(rng.uniform())
    return np.array([np.cos(angle) * size, np.sin(angle) * size, 0.0])


def observe_plate(
    rig: Rig, arm_name: str, target: CharucoTarget, min_corners: int, camera: CameraName = "stereo"
) -> PoseObservation | None:
    """The arm's tool in its base from the encoders and the plate's corners the camera sees
    now: the stereo pair's triangulated in the left camera's frame, the overhead camera's as
    pixels; None if fewer than `min_corners`."""
    if camera == "stereo":
        left, right = (rig.cameras[name] for name in STEREO)
        seen = stereo_target_points(target, left.read().rgb, right.read().rgb, left.info, right.info)
    else:
        one = rig.cameras[camera]
        seen = detect_target(target, one.read().rgb)
    if len(seen.corner_ids) < min_corners:
        return None
    T_base_tool = rig.kinematics.forward(rig.arms[arm_name].measured_jp())
    if camera == "stereo":
        return PoseObservation(T_base_tool, seen.corner_ids, seen.points)
    return PoseObservation(T_base_tool, seen.corner_ids, pixels=seen.points, camera=rig.cameras[camera].info)


def calibrate_arm(
    rig: Rig,
    arm_name: str,
    target: CharucoTarget,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
    centre_base_m: np.ndarray,
    cfg: CalibrationConfig,
    progress: Callable[[int, int], None] | None = None,
    camera: CameraName = "stereo",
    stop: Callable[[], bool] = lambda: False,
) -> CalibrationRun:
    """Visit the planned poses with arm `arm_name` (holding the plate), look at each with
    `camera` (stereo: the pair, or overhead), and fit; `progress(done, total)` after each pose.
    Stopped when `stop()` says so before a pose (the arm holds where it is); CalibrationError if
    too few poses show the plate."""
    arm = rig.arms[arm_name]
    plan = plan_calibration_poses(
        cfg,
        rig.kinematics,
        target,
        T_camera_base_guess,
        T_tool_target_guess,
        centre_base_m,
        arm.measured_jp(),
    )
    seen: list[PoseObservation | None] = []
    measured: list[np.ndarray] = []
    directions: list[np.ndarray] = []
    sides = np.random.default_rng([cfg.seed, 1])
    last = arm.measured_jp()
    for k, q in enumerate(plan):
        if stop():
            raise Stopped(f"calibrate: stopped after {k} of {len(plan)} poses")
        direction = _move_to(rig, arm_name, q, last, cfg, sides)
        last = q
        if rig.clock is not None:
            rig.clock.elapse(cfg.settle_s)
        else:
            time.sleep(cfg.settle_s)  # a robot or a node in real time: the arm settles by itself
        measured.append(arm.measured_jp())
        directions.append(direction)
        seen.append(observe_plate(rig, arm_name, target, cfg.min_corners, camera))
        if progress is not None:
            progress(k + 1, len(plan))
    usable = [o for o in seen if o is not None]
    if len(usable) < MIN_POSES:
        raise CalibrationError(
            f"{camera}/{arm_name}: the plate seen (>= {cfg.min_corners} corners) at {len(usable)} of "
            f"{len(plan)} poses; at least {MIN_POSES} needed (a plate of larger squares, "
            "--square-m, or a smaller --tilt-deg)"
        )
    fit = fit_hand_eye(usable, target.corners_target_m, T_camera_base_guess, T_tool_target_guess)
    return CalibrationRun(tuple(plan), tuple(seen), fit, tuple(measured), tuple(directions))


def _move_to(
    rig: Rig,
    arm_name: str,
    q: np.ndarray,
    last: np.ndarray,
    cfg: CalibrationConfig,
    sides: np.random.Generator,
) -> np.ndarray:
    """Move arm `arm_name` to joints q (6,), from a random side of each joint `cfg.approach_rad`
    away when that is set (and within the limits), and say the direction (6,) each joint last
    moved: -1, 0 (it did not move) or +1."""
    arm = rig.arms[arm_name]
    start = np.asarray(last, float)
    if cfg.approach_rad > 0:
        side = sides.choice([-1.0, 1.0], 6)
        before = q + side * cfg.approach_rad * _APPROACH_SCALE
        if rig.kinematics.within_limits(before):
            arm.move_jp(before)
            arm.wait()
            start = before
    arm.move_jp(q)
    arm.wait()
    return np.sign(np.round(q - start, 9))


def bench_bases_from_fits(T_world_camera: np.ndarray, fits: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """New arm bases (T_world_base, 4 x 4 each) from fitted bases in a camera (`fits`: arm ->
    T_camera_base), the camera kept where the bench file in use puts it (`T_world_camera`): the
    world frame is the bench file's, the arms move to where the camera saw them."""
    return {arm: T_world_camera @ T for arm, T in fits.items()}


def register_arms(
    rig: Rig,
    arms: Sequence[str],
    cameras: Sequence[CameraName],
    bench: BenchConfig,
    target: CharucoTarget,
    cfg: CalibrationConfig,
    say: Callable[[str], None] = lambda _: None,
    stop: Callable[[], bool] = lambda: False,
    after_pose: Callable[[str], None] = lambda _: None,
) -> dict[str, tuple[np.ndarray, CalibrationRun]]:
    """Register each arm to each camera in turn (keys `CAMERA/ARM`): the arm's base in the
    camera as `bench` says it (4, 4) and the run. On a simulator the rig's services put the plate
    in the arm's jaws and take it away after; on a robot it is in the jaws already (one arm). Each
    arm goes back home after its poses; `say` hears the progress and `after_pose(key)` is called
    at each pose, after its look (the simulator's scorer reads the truth there)."""
    camera_poses = {"stereo": bench.stereo.T_world_camera, "overhead": bench.overhead.T_world_camera}
    X = nominal_T_tool_target(target)
    out: dict[str, tuple[np.ndarray, CalibrationRun]] = {}
    for camera in cameras:
        for name in arms:
            if name not in rig.arms:
                raise ConfigError(f"calibrate: unknown arm {name!r}")
            key = f"{camera}/{name}"
            if rig.sim is not None:
                rig.sim.hold_plate(name, target)
            guess = base_in_camera(camera_poses[camera], bench.arm(name).T_world_base)
            centre = (inv_T(bench.arm(name).T_world_base) @ np.r_[bench.world.workspace_center_m, 1.0])[:3]

            def progress(k: int, n: int, key: str = key) -> None:
                after_pose(key)
                say(f"{key}: pose {k} of {n}")

            try:
                run = calibrate_arm(rig, name, target, guess, X, centre, cfg, progress, camera, stop)
                rig.arms[name].move_jp(np.asarray(bench.arm(name).home_jp, float))
                rig.arms[name].wait()
            finally:
                if rig.sim is not None:
                    rig.sim.release_plate()
            out[key] = (guess, run)
    return out
