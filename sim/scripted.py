"""An open-loop scripted handover: the simulator's calibration check, not the controller.

The receiving arm grasps the needle where the giver's *encoder* pose and the known start
configuration say it is, with no visual correction. Cable-driven error makes this miss about
as often as open-loop grasping did on the paper's dVRK (half the time). The scorer (ground
truth) then says who holds the needle.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from houston.control.dh import LND_JAW
from houston.control.errors import HoustonError, IKError
from houston.control.transforms import inv_T, make_T
from houston.sim.arm import SimArm
from houston.sim.config import ARM_NAMES
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.scorer import Scorer
from houston.sim.world import SimWorld


@dataclass(frozen=True)
class ScriptedHandoverConfig:
    """Geometry of the scripted handover (m, rad)."""

    box_size_m: tuple[float, float, float] = (0.06, 0.06, 0.08)
    receiver_grasp_angle_rad: float = np.deg2rad(35.0)
    approach_m: float = 0.01
    motion_timeout_s: float = 15.0
    lift_m: float = 0.01

    def __post_init__(self) -> None:
        if self.approach_m <= 0 or self.motion_timeout_s <= 0:
            raise ValueError("ScriptedHandoverConfig: approach_m and motion_timeout_s must be positive")


@dataclass(frozen=True)
class HandoverOutcome:
    """What happened in one scripted handover."""

    config_id: int
    label: str
    giver: str
    receiver: str
    success: bool
    reason: str
    sim_time_s: float
    wall_time_s: float
    lateral_error_mm: float = field(default=float("nan"))


def other_arm(name: str) -> str:
    """The arm that is not `name`."""
    return ARM_NAMES[1 - ARM_NAMES.index(name)]


def presentation_target(world: SimWorld, giver: str) -> np.ndarray:
    """Where the needle should be handed over: centre at the workspace centre, needle plane
    parallel to the table, tip pointing at the receiver's side. T_world_needle (4, 4)."""
    toward = np.array([1.0, 0.0, 0.0]) if giver == ARM_NAMES[0] else np.array([-1.0, 0.0, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    return make_T(
        np.column_stack([toward, np.cross(z, toward), z]),
        np.array(world.bench.world.workspace_center_m),
    )


def receiver_grasp_pose(T_world_needle: np.ndarray, world: SimWorld, angle_rad: float) -> np.ndarray:
    """Jaw pose T_world_tool (4, 4) that grasps the wire at arc angle `angle_rad` from above:
    jaw x along the wire, jaws approaching as close to straight down as the wire allows."""
    p = T_world_needle[:3, :3] @ world.needle.point(angle_rad) + T_world_needle[:3, 3]
    t = T_world_needle[:3, :3] @ world.needle.tangent(angle_rad)
    down = np.array([0.0, 0.0, -1.0])
    z = down - (down @ t) * t
    z /= np.linalg.norm(z)
    R = np.column_stack([t, np.cross(z, t), z])
    return make_T(R, p - z * world.options.grip_depth_m)


def present(world: SimWorld, giver: SimArm, T_jaw_n: np.ndarray, cfg: ScriptedHandoverConfig) -> None:
    """Move the giver so the kinematically computed needle pose lies flat at the workspace
    centre, trying the needle face up and face down and keeping the smaller rotational error."""
    target = presentation_target(world, giver.name)
    T_base_world = inv_T(giver.T_world_base)
    best = None
    for flip in (np.eye(4), make_T(np.diag([1.0, -1.0, -1.0]))):
        T_base_tool = T_base_world @ target @ flip @ inv_T(T_jaw_n)
        try:
            res = world.kinematics.inverse_in_box(T_base_tool, np.array(cfg.box_size_m), giver.setpoint_jp())
        except IKError:
            continue
        if best is None or res.rotation_error_rad < best.rotation_error_rad:
            best = res
    if best is None:
        raise IKError("no presentation pose for the giver")
    giver.move_jp(best.q)
    giver.wait(cfg.motion_timeout_s)


def lateral_error_m(world: SimWorld, receiver: str, grasp_angle_rad: float) -> float:
    """Ground truth: distance (m) along the closing direction from the receiver's jaw mid-plane
    to the wire point it was sent to grasp."""
    T = inv_T(world.T_world_tool_true(receiver)) @ world.T_world_needle()
    p = T[:3, :3] @ world.needle.point(grasp_angle_rad) + T[:3, 3]
    return float(abs(p[1]))


def scripted_handover(
    world: SimWorld,
    config_id: int,
    giver_name: str = "PSM1",
    needle_id: int = 1,
    seed: int = 0,
    cfg: ScriptedHandoverConfig | None = None,
    on_event: Callable[[float, str], None] | None = None,
) -> HandoverOutcome:
    """Reset to a configuration and run one open-loop handover; the scorer decides success.

    `on_event(sim_time_s, text)` hears each phase as it starts.
    """
    cfg = cfg or ScriptedHandoverConfig()

    def event(text: str) -> None:
        if on_event is not None:
            on_event(world.time_s, text)

    wall = time.perf_counter()
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver_name)
    configuration = StartConfiguration.from_id(config_id)
    receiver_name = other_arm(giver_name)
    giver, receiver = SimArm(world, giver_name), SimArm(world, receiver_name)
    scorer = Scorer(world)
    T_jaw_n = T_jaw_needle(configuration, world.needle, world.options.grip_depth_m)
    error = float("nan")

    def outcome(success: bool, reason: str) -> HandoverOutcome:
        return HandoverOutcome(
            config_id,
            configuration.label(),
            giver_name,
            receiver_name,
            success,
            reason,
            world.time_s,
            time.perf_counter() - wall,
            error * 1e3,
        )

    event(
        f"reset: {giver_name} holds needle {needle_id} in configuration {config_id} ({configuration.label()})"
    )
    try:
        event(f"{giver_name} presents the needle flat at the workspace centre")
        present(world, giver, T_jaw_n, cfg)
        T_world_needle_kin = giver.measured_cp() @ T_jaw_n
        T_grasp = receiver_grasp_pose(T_world_needle_kin, world, cfg.receiver_grasp_angle_rad)
        T_pre = T_grasp @ make_T(p=np.array([0.0, 0.0, -cfg.approach_m]))
        event(f"{receiver_name} approaches the needle where {giver_name}'s encoders put it")
        receiver.jaw_move(LND_JAW.open_rad)
        for step in (
            receiver.move_cp(T_pre),
            receiver.wait(cfg.motion_timeout_s),
            receiver.move_cp(T_grasp),
        ):
            if getattr(step, "accepted", True) is False:
                return outcome(False, f"receiver motion refused: {step.reason}")  # type: ignore[union-attr]
        receiver.wait(cfg.motion_timeout_s)
        error = lateral_error_m(world, receiver_name, cfg.receiver_grasp_angle_rad)
        event(f"{receiver_name} closes its jaws ({error * 1e3:.2f} mm from the wire, ground truth)")
        receiver.jaw_move(LND_JAW.closed_rad)
        receiver.wait(cfg.motion_timeout_s)
        event(f"{giver_name} opens its jaws; {receiver_name} lifts")
        giver.jaw_move(LND_JAW.open_rad)
        giver.wait(cfg.motion_timeout_s)
        T_lift = receiver.setpoint_cp() @ make_T(p=np.array([0.0, 0.0, -cfg.lift_m]))
        receiver.move_cp(T_lift)
        receiver.wait(cfg.motion_timeout_s)
        world.run_until(lambda: False, 0.3)
    except HoustonError as exc:
        return outcome(False, str(exc))
    verdict = scorer.verdict(receiver_name)
    event(f"scorer: {'success' if verdict.success else 'failure'}: {verdict.reason}")
    return outcome(verdict.success, verdict.reason)


def scripted_grid(
    world: SimWorld,
    givers: tuple[str, ...] = ARM_NAMES,
    needle_id: int = 1,
    seed: int = 0,
    config_ids: tuple[int, ...] = tuple(range(28)),
) -> list[HandoverOutcome]:
    """Run the scripted handover in every configuration and direction."""
    return [
        scripted_handover(world, cid, giver, needle_id, seed + 1000 * gi + cid)
        for gi, giver in enumerate(givers)
        for cid in config_ids
    ]
