"""`SimArm`: the arm interface on the in-process simulator (commands go through the safety checks)."""

from __future__ import annotations

import logging
from collections import Counter

import numpy as np

from houston.core.errors import CommandRejected, IKError
from houston.core.interfaces import CommandResult, OperatingState
from houston.core.safety import (
    check_in_workspace,
    check_jaw_command,
    check_joint_command,
    check_pose_command,
)
from houston.core.transforms import inv_T
from houston.sim.world import SimWorld

log = logging.getLogger(__name__)


class SimArm:
    """One simulated PSM. Motion happens in simulated time: `wait` advances the world."""

    def __init__(self, world: SimWorld, name: str) -> None:
        if name not in world.arms:
            raise KeyError(f"no arm {name!r} in the simulator")
        self.world = world
        self.name = name
        self._state = world.arms[name]
        self.rejected: Counter[str] = Counter()

    @property
    def T_world_base(self) -> np.ndarray:
        return self._state.T_world_base.copy()

    def operating_state(self) -> OperatingState:
        return OperatingState.ENABLED

    def measured_jp(self) -> np.ndarray:
        return self._state.cable.measured(self._state.motion.q)

    def setpoint_jp(self) -> np.ndarray:
        return self._state.motion.q.copy()

    def goal_jp(self) -> np.ndarray:
        """Where the current motion ends (6,)."""
        return self._state.motion.goal.copy()

    def measured_cp(self) -> np.ndarray:
        return self._state.T_world_base @ self.world.kinematics.forward(self.measured_jp())

    def setpoint_cp(self) -> np.ndarray:
        """Kinematic pose of the current joint setpoint, T_world_tool (4, 4)."""
        return self._state.T_world_base @ self.world.kinematics.forward(self.setpoint_jp())

    def jaw_measured(self) -> float:
        return float(self._state.jaw.q[0])

    def _refuse(self, command: str, reason: str) -> CommandResult:
        self.rejected[command] += 1
        log.warning("%s %s refused: %s", self.name, command, reason)
        return CommandResult(False, reason)

    def _joint(self, command: str, q: object, servo: bool) -> CommandResult:
        try:
            q_ok = check_joint_command(q, self.setpoint_jp(), self.world.options.limits, servo=servo)
            world = self.world.bench.world
            T_world_tool = self._state.T_world_base @ self.world.kinematics.forward(q_ok)
            check_in_workspace(
                T_world_tool[:3, 3], np.array(world.workspace_min_m), np.array(world.workspace_max_m)
            )
        except CommandRejected as exc:
            return self._refuse(command, exc.reason)
        self._state.motion.set_goal(q_ok)
        return CommandResult(True, sent=q_ok)

    def _cartesian(self, command: str, T_world_tool: object, servo: bool) -> CommandResult:
        try:
            T = check_pose_command(T_world_tool)
            world = self.world.bench.world
            check_in_workspace(T[:3, 3], np.array(world.workspace_min_m), np.array(world.workspace_max_m))
        except CommandRejected as exc:
            return self._refuse(command, exc.reason)
        try:
            q = self.world.kinematics.inverse(inv_T(self._state.T_world_base) @ T, self.goal_jp())
        except IKError as exc:
            return self._refuse(command, f"pose unreachable: {exc}")
        return self._joint(command, q, servo)

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint("servo_jp", q, servo=True)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint("move_jp", q, servo=False)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian("servo_cp", T_world_tool, servo=True)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian("move_cp", T_world_tool, servo=False)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        try:
            angle = check_jaw_command(angle_rad, self.world.options.limits)
        except CommandRejected as exc:
            return self._refuse("jaw_move", exc.reason)
        self._state.jaw.set_goal(np.array([angle]))
        return CommandResult(True, sent=np.array([angle]))

    def hold(self) -> CommandResult:
        motion, jaw = self._state.motion, self._state.jaw
        motion.set_goal(motion.q.copy())
        jaw.set_goal(jaw.q.copy())
        return CommandResult(True, sent=motion.q.copy())

    def is_moving(self) -> bool:
        """Whether the arm or its jaw is still moving toward a goal."""
        jaw = self._state.jaw
        blocked = self.name in self.world.holders and jaw.goal[0] < jaw.q[0]
        return self._state.motion.moving or (jaw.moving and not blocked)

    def wait(self, timeout_s: float = 10.0) -> bool:
        return self.world.run_until(lambda: not self.is_moving(), timeout_s)
