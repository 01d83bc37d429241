"""An open-loop handover: the simulator's calibration check, not the controller.

The receiving arm grasps the needle where the giver's *encoder* pose and the known start
configuration say it is, with no visual correction, so the giver's cable-driven error adds to
the receiver's and it misses more often than the Open Loop baseline, which the cable error is
calibrated on (docs/calibration.md); with the error off it never misses. Ground truth then says
who holds the needle. It runs on any `Rig`: the in-process simulator or the bus.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from houston.control.grasp_approach import send_approach
from houston.control.grasp_geometry import arc_point, top_down_grasp
from houston.control.handover_config import GRASP_ANGLE_RAD, HandoverConfig
from houston.control.presentation import PresentationConfig, flat_pose_ik, handover_targets
from houston.core.bench import ARM_NAMES, BenchConfig, other_arm
from houston.core.errors import ConfigError, HoustonError, IKError
from houston.core.interfaces import CommandResult
from houston.core.rig import GroundTruth, Rig, SimControl
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, make_T
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.needle import NeedleSpec, needle_by_id
from houston.sim.scorer import handover_verdict

__all__ = [
    "HandoverOutcome",
    "OpenLoopHandoverConfig",
    "format_grid",
    "lateral_error_m",
    "open_loop_grid",
    "open_loop_handover",
    "present",
    "presentation_targets",
    "receiver_grasp_pose",
    "services",
]


@dataclass(frozen=True)
class OpenLoopHandoverConfig:
    """Geometry of the open-loop handover (m, rad)."""

    box_size_m: tuple[float, float, float] = (0.06, 0.06, 0.08)
    receiver_grasp_angle_rad: float = GRASP_ANGLE_RAD
    approach_m: float = 0.01
    motion_timeout_s: float = 15.0
    lift_m: float = 0.01
    settle_s: float = 0.3

    def __post_init__(self) -> None:
        if self.approach_m <= 0 or self.motion_timeout_s <= 0:
            raise ValueError("OpenLoopHandoverConfig: approach_m and motion_timeout_s must be positive")


@dataclass(frozen=True)
class HandoverOutcome:
    """What happened in one open-loop handover."""

    config_id: int
    label: str
    giver: str
    receiver: str
    success: bool
    reason: str
    sim_time_s: float
    wall_time_s: float
    lateral_error_mm: float = field(default=float("nan"))


def presentation_targets(
    bench: BenchConfig, giver: str, grasp_angle_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """Where the needle should be handed over (`handover_targets`): centre at the workspace
    centre, needle plane parallel to the table, tip pointing at the receiver's side; face up and
    face down, T_world_needle (4, 4) each."""
    toward = np.array([1.0, 0.0, 0.0]) if giver == ARM_NAMES[0] else np.array([-1.0, 0.0, 0.0])
    return handover_targets(np.array(bench.world.workspace_center_m), toward, grasp_angle_rad)


def receiver_grasp_pose(
    T_world_needle: np.ndarray,
    needle: NeedleSpec,
    angle_rad: float,
) -> np.ndarray:
    """Jaw pose T_world_tool (4, 4) that grasps the wire at arc angle `angle_rad` from above."""
    point, tangent = arc_point(T_world_needle, needle.radius_m, angle_rad)
    return top_down_grasp(point, tangent, LND_JAW.grip_depth_m)


def present(rig: Rig, giver: str, T_jaw_n: np.ndarray, cfg: OpenLoopHandoverConfig) -> None:
    """Move the giver so the kinematically computed needle pose lies flat at the workspace
    centre, trying the needle face up and face down and keeping the smaller rotational error."""
    arm = rig.arms[giver]
    try:
        best, _ = flat_pose_ik(
            rig.kinematics,
            arm,
            presentation_targets(rig.bench, giver, cfg.receiver_grasp_angle_rad),
            T_jaw_n,
            cfg.box_size_m,
            PresentationConfig().min_tool_height_m,
        )
    except IKError:
        raise IKError("no presentation pose for the giver") from None
    _check(arm.move_jp(best.q), "giver")
    arm.wait(cfg.motion_timeout_s)


def lateral_error_m(truth: GroundTruth, receiver: str, needle: NeedleSpec, grasp_angle_rad: float) -> float:
    """Ground truth: distance (m) along the closing direction from the receiver's jaw mid-plane
    to the wire point it was sent to grasp."""
    T = inv_T(truth.T_world_tool[receiver]) @ truth.T_world_needle
    p = T[:3, :3] @ needle.point(grasp_angle_rad) + T[:3, 3]
    return float(abs(p[1]))


class _Refused(HoustonError):
    pass


def _check(result: CommandResult, who: str) -> None:
    if not result.accepted:
        raise _Refused(f"{who} motion refused: {result.reason}")


def services(rig: Rig) -> SimControl:
    """The rig's simulator services; ConfigError on a robot (the script reads ground truth)."""
    if rig.sim is None:
        raise ConfigError("the open-loop handover needs the simulator's ground truth; this rig is a robot")
    return rig.sim


def open_loop_handover(
    rig: Rig,
    config_id: int,
    giver_name: str = "PSM1",
    needle_id: int = 1,
    seed: int = 0,
    cfg: OpenLoopHandoverConfig | None = None,
    on_event: Callable[[float, str], None] | None = None,
) -> HandoverOutcome:
    """Reset to a configuration and run one open-loop handover; ground truth decides success.

    `on_event(sim_time_s, text)` hears each phase as it starts.
    """
    cfg = cfg or OpenLoopHandoverConfig()
    sim = services(rig)
    wall = time.perf_counter()
    configuration = StartConfiguration.from_id(config_id)
    needle = needle_by_id(needle_id)
    receiver_name = other_arm(giver_name)
    sim.reset(config_id, needle_id=needle_id, seed=seed, giver=giver_name)
    giver, receiver = rig.arms[giver_name], rig.arms[receiver_name]
    T_jaw_n = T_jaw_needle(configuration, needle, LND_JAW.grip_depth_m)
    error = float("nan")
    t_start = sim.ground_truth().sim_time_s

    def event(text: str) -> None:
        if on_event is not None:
            on_event(sim.ground_truth().sim_time_s - t_start, text)

    def outcome(success: bool, reason: str) -> HandoverOutcome:
        return HandoverOutcome(
            config_id,
            configuration.label(),
            giver_name,
            receiver_name,
            success,
            reason,
            sim.ground_truth().sim_time_s - t_start,
            time.perf_counter() - wall,
            error * 1e3,
        )

    event(
        f"reset: {giver_name} holds needle {needle_id} in configuration {config_id} ({configuration.label()})"
    )
    try:
        event(f"{giver_name} presents the needle flat at the workspace centre")
        present(rig, giver_name, T_jaw_n, cfg)
        T_world_needle_kin = giver.measured_cp() @ T_jaw_n
        event(f"{receiver_name} approaches the needle where {giver_name}'s encoders put it")
        _check(receiver.jaw_move(LND_JAW.open_rad), "receiver")
        T_grasp, approached = send_approach(
            receiver,
            receiver_grasp_pose(T_world_needle_kin, needle, cfg.receiver_grasp_angle_rad),
            cfg.approach_m,
            HandoverConfig(),
        )
        _check(approached, "receiver")
        receiver.wait(cfg.motion_timeout_s)
        _check(receiver.move_cp(T_grasp), "receiver")
        receiver.wait(cfg.motion_timeout_s)
        error = lateral_error_m(sim.ground_truth(), receiver_name, needle, cfg.receiver_grasp_angle_rad)
        event(f"{receiver_name} closes its jaws ({error * 1e3:.2f} mm from the wire, ground truth)")
        _check(receiver.jaw_move(LND_JAW.closed_rad), "receiver")
        receiver.wait(cfg.motion_timeout_s)
        event(f"{giver_name} opens its jaws; {receiver_name} lifts")
        _check(giver.jaw_move(LND_JAW.open_rad), "giver")
        giver.wait(cfg.motion_timeout_s)
        _check(
            receiver.move_cp(receiver.measured_cp() @ make_T(p=np.array([0.0, 0.0, -cfg.lift_m]))), "receiver"
        )
        receiver.wait(cfg.motion_timeout_s)
        sim.settle(cfg.settle_s)
    except HoustonError as exc:
        return outcome(False, str(exc))
    verdict = handover_verdict(sim.ground_truth(), receiver_name)
    event(f"scorer: {'success' if verdict.success else 'failure'}: {verdict.reason}")
    return outcome(verdict.success, verdict.reason)


def open_loop_grid(
    rig: Rig,
    givers: tuple[str, ...] = ARM_NAMES,
    needle_id: int = 1,
    seed: int = 0,
    config_ids: tuple[int, ...] = tuple(range(28)),
) -> list[HandoverOutcome]:
    """Run the open-loop handover in every configuration and direction."""
    return [
        open_loop_handover(rig, cid, giver, needle_id, seed + 1000 * gi + cid)
        for gi, giver in enumerate(givers)
        for cid in config_ids
    ]


def format_grid(outcomes: list[HandoverOutcome]) -> list[str]:
    """Per-configuration table and overall success rate of a grid run."""
    givers = sorted({o.giver for o in outcomes})
    header = f"{'id':>3} {'configuration':24s} " + " ".join(f"{g + '->':>10s}" for g in givers)
    lines = [header]
    by_key = {(o.config_id, o.giver): o for o in outcomes}
    for cid in sorted({o.config_id for o in outcomes}):
        label = next(o.label for o in outcomes if o.config_id == cid)
        cells = []
        for g in givers:
            o = by_key.get((cid, g))
            cells.append(f"{'-' if o is None else ('ok' if o.success else 'MISS'):>10s}")
        lines.append(f"{cid:>3} {label:24s} " + " ".join(cells))
    n_ok = sum(o.success for o in outcomes)
    sim_s = sum(o.sim_time_s for o in outcomes)
    lines.append(
        f"open-loop success: {n_ok}/{len(outcomes)} = {n_ok / max(len(outcomes), 1):.1%} "
        f"({sim_s:.0f} simulated s)"
    )
    return lines
