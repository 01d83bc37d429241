"""The command safety layer: the checks every robot command passes before it is executed
(finite, within limits, inside the workspace, small steps) and `SafeArm`, the one wrapper that
applies them to any arm."""

from __future__ import annotations

import logging
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.dh import PSM_LND_DH
from houston.core.errors import CommandRejected, HoustonError
from houston.core.interfaces import Arm, ArmWrapper, CommandResult
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW

__all__ = [
    "JOINT_NAMES",
    "CommandLimits",
    "SafeArm",
    "Workspace",
    "check_in_workspace",
    "check_jaw_command",
    "check_joint_command",
    "check_pose_command",
]

log = logging.getLogger(__name__)

JOINT_NAMES = tuple(j.name for j in PSM_LND_DH)


@dataclass(frozen=True)
class CommandLimits:
    """Joint limits (6,), how far a value may lie outside them and still be clipped, and the
    largest joint step (6,) one servo command may ask for (rad or m)."""

    lower: np.ndarray = field(default_factory=lambda: np.array([j.lower for j in PSM_LND_DH]))
    upper: np.ndarray = field(default_factory=lambda: np.array([j.upper for j in PSM_LND_DH]))
    clip_tolerance: np.ndarray = field(default_factory=lambda: np.array([1e-3, 1e-3, 1e-4, 1e-3, 1e-3, 1e-3]))
    servo_step_max: np.ndarray = field(default_factory=lambda: np.array([0.05, 0.05, 0.01, 0.3, 0.3, 0.3]))
    jaw_lower_rad: float = LND_JAW.lower_rad
    jaw_upper_rad: float = LND_JAW.upper_rad

    def __post_init__(self) -> None:
        for name in ("lower", "upper", "clip_tolerance", "servo_step_max"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (6,) or not np.all(np.isfinite(value)):
                raise ValueError(f"CommandLimits.{name}: expected 6 finite values")
            object.__setattr__(self, name, value)
        if np.any(self.lower >= self.upper):
            raise ValueError("CommandLimits: lower limits must be below upper limits")
        if np.any(self.servo_step_max <= 0) or np.any(self.clip_tolerance < 0):
            raise ValueError("CommandLimits: servo_step_max must be positive, clip_tolerance >= 0")


def check_joint_command(
    q: object, q_current: np.ndarray, limits: CommandLimits, *, servo: bool
) -> np.ndarray:
    """The joint command to execute (6,), clipped into the limits; raises CommandRejected.

    `servo` commands must also stay within `servo_step_max` of `q_current`.
    """
    try:
        q_arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise CommandRejected(f"joint command is not numeric: {q!r}") from None
    if q_arr.shape != (6,):
        raise CommandRejected(f"joint command must have 6 values, got shape {q_arr.shape}")
    if not np.all(np.isfinite(q_arr)):
        bad = [JOINT_NAMES[i] for i in np.flatnonzero(~np.isfinite(q_arr))]
        raise CommandRejected(f"joint command is not finite in {', '.join(bad)}")
    below = q_arr < limits.lower - limits.clip_tolerance
    above = q_arr > limits.upper + limits.clip_tolerance
    if np.any(below | above):
        i = int(np.flatnonzero(below | above)[0])
        raise CommandRejected(
            f"{JOINT_NAMES[i]} = {q_arr[i]:.4f} is outside its limits "
            f"[{limits.lower[i]:.4f}, {limits.upper[i]:.4f}]"
        )
    q_arr = np.clip(q_arr, limits.lower, limits.upper)
    if servo:
        step = np.abs(q_arr - q_current)
        over = step > limits.servo_step_max
        if np.any(over):
            i = int(np.flatnonzero(over)[0])
            raise CommandRejected(
                f"{JOINT_NAMES[i]} would jump {step[i]:.4f}, more than the servo step bound "
                f"{limits.servo_step_max[i]:.4f}"
            )
    return q_arr


def check_pose_command(T: object) -> np.ndarray:
    """The pose command (4, 4) if it is a finite rigid transform; raises CommandRejected."""
    try:
        T_arr = np.asarray(T, dtype=float)
    except (TypeError, ValueError):
        raise CommandRejected(f"pose command is not numeric: {T!r}") from None
    if T_arr.shape != (4, 4):
        raise CommandRejected(f"pose command must be 4x4, got shape {T_arr.shape}")
    if not np.all(np.isfinite(T_arr)):
        raise CommandRejected("pose command is not finite")
    R = T_arr[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
        raise CommandRejected("pose command rotation is not a proper rotation matrix")
    if not np.allclose(T_arr[3], [0, 0, 0, 1]):
        raise CommandRejected("pose command last row must be [0, 0, 0, 1]")
    return T_arr


def check_jaw_command(angle_rad: object, limits: CommandLimits) -> float:
    """The jaw angle to execute (rad); raises CommandRejected if not finite or out of limits."""
    try:
        angle = float(angle_rad)  # type: ignore[arg-type]  # any input: float() says what is not a number
    except (TypeError, ValueError):
        raise CommandRejected(f"jaw command is not a number: {angle_rad!r}") from None
    if not np.isfinite(angle):
        raise CommandRejected("jaw command is not finite")
    if not limits.jaw_lower_rad - 1e-3 <= angle <= limits.jaw_upper_rad + 1e-3:
        raise CommandRejected(
            f"jaw = {angle:.4f} is outside its limits "
            f"[{limits.jaw_lower_rad:.4f}, {limits.jaw_upper_rad:.4f}]"
        )
    return float(np.clip(angle, limits.jaw_lower_rad, limits.jaw_upper_rad))


def check_in_workspace(p_world: np.ndarray, lower_m: np.ndarray, upper_m: np.ndarray) -> None:
    """Raise CommandRejected if a tool position (3,) lies outside the workspace box (m)."""
    p = np.asarray(p_world, dtype=float)
    if np.any(p < lower_m) or np.any(p > upper_m):
        lo = ", ".join(f"{v:.3f}" for v in lower_m)
        hi = ", ".join(f"{v:.3f}" for v in upper_m)
        raise CommandRejected(
            f"target tool position ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m is outside the workspace "
            f"box ({lo}) .. ({hi})"
        )


@dataclass(frozen=True)
class Workspace:
    """The box (m, world frame) the tool's control point must stay in."""

    lower_m: np.ndarray
    upper_m: np.ndarray

    def __post_init__(self) -> None:
        for name in ("lower_m", "upper_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise ValueError(f"Workspace.{name}: expected 3 finite values (m)")
            object.__setattr__(self, name, value)
        if np.any(self.lower_m >= self.upper_m):
            raise ValueError("Workspace: lower corner must be below the upper corner")

    def check(self, p_world: np.ndarray) -> None:
        """Raise CommandRejected if a tool position (3,) lies outside the box."""
        check_in_workspace(p_world, self.lower_m, self.upper_m)


class SafeArm(ArmWrapper):
    """An arm whose every command passes the safety checks before it reaches the arm: finite,
    within the joint and jaw limits, inside the workspace box, servo steps within the step bound.

    The one safety layer for every arm, simulated or on the bus. A refused command is not sent:
    it returns `CommandResult(False, reason)`, is logged and counted in `rejected`; an accepted
    one is sent clipped into the limits, and the result says what was sent. State queries, `hold`
    and `wait` pass through (`ArmWrapper`).
    """

    def __init__(
        self,
        arm: Arm,
        kinematics: PsmKinematics,
        workspace: Workspace,
        limits: CommandLimits | None = None,
    ) -> None:
        super().__init__(arm)
        self.kinematics = kinematics
        self.workspace = workspace
        self.limits = limits or CommandLimits()
        self.rejected: Counter[str] = Counter()

    @classmethod
    def on_bench(
        cls,
        arm: Arm,
        bench: BenchConfig,
        kinematics: PsmKinematics | None = None,
        limits: CommandLimits | None = None,
    ) -> SafeArm:
        """`arm` behind the checks, inside the bench's workspace box."""
        box = Workspace(np.array(bench.world.workspace_min_m), np.array(bench.world.workspace_max_m))
        return cls(arm, kinematics or PsmKinematics(), box, limits)

    def _refuse(self, command: str, reason: str) -> CommandResult:
        self.rejected[command] += 1
        log.warning("%s %s refused: %s", self._arm.name, command, reason)
        return CommandResult(False, reason)

    def _joint(self, command: str, q: object, servo: bool) -> np.ndarray | CommandResult:
        try:
            q_ok = check_joint_command(q, self._arm.setpoint_jp(), self.limits, servo=servo)
            self.workspace.check((self._arm.T_world_base @ self.kinematics.forward(q_ok))[:3, 3])
        except HoustonError as exc:
            return self._refuse(command, getattr(exc, "reason", str(exc)))
        return q_ok

    def _pose(self, command: str, T_world_tool: object) -> np.ndarray | CommandResult:
        try:
            T = check_pose_command(T_world_tool)
            self.workspace.check(T[:3, 3])
        except HoustonError as exc:
            return self._refuse(command, getattr(exc, "reason", str(exc)))
        return T

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        checked = self._joint("servo_jp", q, servo=True)
        return checked if isinstance(checked, CommandResult) else self._arm.servo_jp(checked)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        checked = self._joint("move_jp", q, servo=False)
        return checked if isinstance(checked, CommandResult) else self._arm.move_jp(checked)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        checked = self._pose("servo_cp", T_world_tool)
        return checked if isinstance(checked, CommandResult) else self._arm.servo_cp(checked)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        checked = self._pose("move_cp", T_world_tool)
        return checked if isinstance(checked, CommandResult) else self._arm.move_cp(checked)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        try:
            angle = check_jaw_command(angle_rad, self.limits)
        except CommandRejected as exc:
            return self._refuse("jaw_move", exc.reason)
        return self._arm.jaw_move(angle)
