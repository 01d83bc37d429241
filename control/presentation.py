"""Phase 1 of the paper, active needle presentation: acquisition, then Algorithm 1 twice.

1. Acquisition: home pose, then rotations of the gripper about world z and x until RANSAC sees
   at least `MIN_INLIERS` points on the needle.
2. Presentation: servo c_n toward the left stereo camera, rotating about c_n x (p_cam - c_p).
3. Handover positioning: tolerance-box IK putting c_p at the workspace centre, c_t pointing
   toward the other gripper (the chord from the receiver's grasp point to the tip runs toward it)
   and c_n orthogonal to the table (trying the needle face up and face down and
   keeping the smaller rotational error), then the servo on the remaining rotation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from houston.control.grasp_geometry import counter_clockwise_frame
from houston.control.needle_observer import Observer, needle_frame
from houston.control.needle_track import seen
from houston.control.servo import FixedPointServo, ServoConfig, ServoResult, ServoStep
from houston.core.errors import IKError
from houston.core.interfaces import Arm
from houston.core.needle_state import NeedleState
from houston.core.psm import BoxIkResult, PsmKinematics
from houston.core.transforms import inv_T, make_T, rot_x, rot_z, so3_exp, so3_log

__all__ = [
    "PresentationConfig",
    "acquire",
    "facing_target",
    "flat_pose_ik",
    "handover_targets",
    "position_for_handover",
    "present_to_camera",
]

Event = Callable[[str, dict], None]


@dataclass(frozen=True)
class PresentationConfig:
    """The paper's parameters: acquisition rotations, servo N_max / tolerance (rad), the IK
    tolerance box (m), raised where needed so the tool stays `min_tool_height_m` above the table
    (world z = 0), and the largest rotation one servo update may ask for (rad)."""

    acquisition_step_rad: float = np.deg2rad(30.0)
    acquisition_rotations: int = 8
    servo: ServoConfig = field(
        default_factory=lambda: ServoConfig(max_iterations=6, tolerance=np.deg2rad(3.0))
    )
    box_size_m: tuple[float, float, float] = (0.06, 0.06, 0.08)
    min_tool_height_m: float = 0.01
    max_update_rad: float = np.deg2rad(35.0)
    motion_timeout_s: float = 10.0


def _rotate_tool(arm: Arm, R_world: np.ndarray, pivot_world: np.ndarray, timeout_s: float) -> bool:
    """Rotate the tool by R_world about a world point; wait; whether it was accepted."""
    T = arm.measured_cp()
    T_new = make_T(R_world, pivot_world - R_world @ pivot_world) @ T
    result = arm.move_cp(T_new)
    if result.accepted:
        arm.wait(timeout_s)
    return result.accepted


def acquire(
    arm: Arm,
    home_jp: np.ndarray,
    observer: Observer,
    cfg: PresentationConfig,
    on_event: Event | None = None,
) -> NeedleState:
    """Home, then rotate about world z and x until the needle is seen; the last estimate."""
    emit = on_event or (lambda *_: None)
    arm.move_jp(home_jp)
    arm.wait(cfg.motion_timeout_s)
    state = observer.observe(arm)
    emit("acquire", {"iteration": 0, "inliers": state.inliers})
    for k in range(cfg.acquisition_rotations):
        if seen(state):
            break
        R = (rot_z if k % 2 == 0 else rot_x)(cfg.acquisition_step_rad)
        _rotate_tool(arm, R, arm.measured_cp()[:3, 3], cfg.motion_timeout_s)
        state = observer.observe(arm)
        emit("acquire", {"iteration": k + 1, "axis": "zx"[k % 2], "inliers": state.inliers})
    return state


def _clipped(rotvec: np.ndarray, limit: float) -> np.ndarray:
    angle = float(np.linalg.norm(rotvec))
    return rotvec if angle <= limit else rotvec * (limit / angle)


Rotation = tuple[np.ndarray, np.ndarray]  # rotation vector (rad, world) and pivot (m, world)


def _rotation_servo(
    arm: Arm,
    observer: Observer,
    distance: Callable[[NeedleState], Rotation],
    cfg: PresentationConfig,
    phase: str,
    emit: Event,
    first_iteration: int = 0,
) -> ServoResult:
    """Algorithm 1 whose updates rotate the tool about a pivot, clipped to max_update_rad."""

    def estimate() -> NeedleState | None:
        state = observer.observe(arm)
        return state if seen(state) else None

    def clipped(state: NeedleState) -> Rotation:
        rotvec, pivot = distance(state)
        return _clipped(rotvec, cfg.max_update_rad), pivot

    def apply(update: Rotation) -> bool:
        return _rotate_tool(arm, so3_exp(update[0]), update[1], cfg.motion_timeout_s)

    def step(s: ServoStep) -> None:
        emit(
            phase, {"iteration": s.iteration + first_iteration, "update_size": s.update_size, "seen": s.seen}
        )

    def scale(update: Rotation, factor: float) -> Rotation:
        return update[0] * factor, update[1]

    def size(update: Rotation) -> float:
        return float(np.linalg.norm(update[0]))

    servo = FixedPointServo(estimate, clipped, size, apply, cfg.servo, scale)
    return servo.run(step)


def present_to_camera(
    arm: Arm,
    observer: Observer,
    camera_position_world: np.ndarray,
    cfg: PresentationConfig,
    on_event: Event | None = None,
) -> ServoResult:
    """Algorithm 1 aligning c_n toward the camera."""

    def distance(state: NeedleState) -> Rotation:
        assert state.normal is not None and state.center is not None
        toward = camera_position_world - state.center
        toward /= np.linalg.norm(toward)
        axis = np.cross(state.normal, toward)
        angle = np.arctan2(np.linalg.norm(axis), state.normal @ toward)
        return axis / max(np.linalg.norm(axis), 1e-12) * angle, state.center

    return _rotation_servo(arm, observer, distance, cfg, "present", on_event or (lambda *_: None))


def handover_targets(
    center_world: np.ndarray, toward_world: np.ndarray, grasp_angle_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """The two T_world_needle (4, 4) of the handover pose, face up (normal +z) and face down
    (normal -z), in the needle frame whose arc runs counter-clockwise about z from the tip on +x:
    centre at `center_world` (m), needle plane parallel to the table, and the tip pointing
    horizontally along `toward_world` (world): the chord from the receiver's grasp point
    (`grasp_angle_rad` along the arc from the tip) to the tip runs that way, so the wire between
    them, where the receiver grasps, runs toward the receiver."""
    d = np.array([toward_world[0], toward_world[1], 0.0])
    d /= np.linalg.norm(d)
    half = grasp_angle_rad / 2
    chord = np.array([np.sin(half), -np.cos(half), 0.0])  # grasp point to tip, needle frame
    z_needle = np.array([0.0, 0.0, 1.0])
    R_needle = np.column_stack([chord, np.cross(z_needle, chord), z_needle])
    targets = []
    for z in (np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])):
        R_world = np.column_stack([d, np.cross(z, d), z])
        targets.append(make_T(R_world @ R_needle.T, np.asarray(center_world, float)))
    return targets[0], targets[1]


def facing_target(targets: tuple[np.ndarray, np.ndarray], T_world_needle: np.ndarray) -> np.ndarray:
    """The one of `handover_targets` whose face (normal up or down) the needle frame shows."""
    return targets[0] if T_world_needle[2, 2] >= 0 else targets[1]


def flat_pose_ik(
    kinematics: PsmKinematics,
    arm: Arm,
    targets: tuple[np.ndarray, ...],
    T_tool_needle: np.ndarray,
    box_size_m: tuple[float, float, float],
    min_tool_height_m: float = 0.0,
) -> tuple[BoxIkResult, np.ndarray]:
    """Tolerance-box IK putting the needle (its frame in the tool: `T_tool_needle`) at one of the
    target poses T_world_needle (face up and face down: curvature toward / away), keeping the
    smaller rotational error; (solution, target used). The box (m, centred on the tool's target)
    is raised where its floor would lie below `min_tool_height_m` (world z; the box is the base
    frame's, whose z is the world's on a level bench). Raises IKError when none is reachable."""
    T_base_world = inv_T(arm.T_world_base)
    best: tuple[BoxIkResult, np.ndarray] | None = None
    for target in targets:
        T_world_tool = target @ inv_T(T_tool_needle)
        below = min_tool_height_m - (T_world_tool[2, 3] - box_size_m[2] / 2)
        if below > 0:
            T_world_tool = make_T(p=np.array([0.0, 0.0, below])) @ T_world_tool
        try:
            res = kinematics.inverse_in_box(
                T_base_world @ T_world_tool, np.array(box_size_m), arm.setpoint_jp()
            )
        except IKError:
            continue
        if best is None or res.rotation_error_rad < best[0].rotation_error_rad:
            best = (res, target)
    if best is None:
        raise IKError("no tolerance-box IK solution for the flat needle pose")
    return best


def position_for_handover(
    arm: Arm,
    other: Arm,
    observer: Observer,
    kinematics: PsmKinematics,
    center_world: np.ndarray,
    cfg: PresentationConfig,
    grasp_angle_rad: float,
    on_event: Event | None = None,
    carried: Callable[[Arm], NeedleState | None] | None = None,
) -> ServoResult:
    """IK to the handover pose (`handover_targets`, the receiver to grasp `grasp_angle_rad` along
    the arc from the tip) from the current estimate, then Algorithm 1 on the remainder. When the
    needle is not seen now, `carried` may give the last view of it moved by the holder's encoders
    (the needle is rigid in the jaws that held it then)."""
    emit = on_event or (lambda *_: None)
    state = observer.observe(arm)
    if not seen(state):
        last = None if carried is None else carried(arm)
        if last is None:
            return ServoResult(False, (), "needle not seen before positioning")
        state = last
    targets = handover_targets(center_world, other.measured_cp()[:3, 3] - center_world, grasp_angle_rad)
    T_tool_needle = inv_T(arm.measured_cp()) @ counter_clockwise_frame(state, needle_frame(state))
    try:
        best, target = flat_pose_ik(
            kinematics, arm, targets, T_tool_needle, cfg.box_size_m, cfg.min_tool_height_m
        )
    except IKError:
        return ServoResult(False, (), "no IK solution for the handover pose")
    emit("position", {"iteration": 0, "rotation_error_rad": best.rotation_error_rad, "target": target})
    arm.move_jp(best.q)
    arm.wait(cfg.motion_timeout_s)

    def distance(s: NeedleState) -> Rotation:
        T = counter_clockwise_frame(s, needle_frame(s))
        goal = facing_target(targets, T)
        return so3_log(goal[:3, :3] @ T[:3, :3].T), T[:3, 3]

    return _rotation_servo(arm, observer, distance, cfg, "position", emit, first_iteration=1)
