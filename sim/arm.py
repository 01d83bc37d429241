"""`SimArm`: the arm interface on the in-process simulator, and `sim_arms`, the world's arms
behind the one safety layer (`houston.core.safety.SafeArm`)."""

from __future__ import annotations

import numpy as np

from houston.core.errors import CommandRejected, IKError
from houston.core.interfaces import CommandResult, OperatingState
from houston.core.safety import SafeArm, check_joint_command
from houston.core.transforms import inv_T
from houston.sim.world import SimWorld

__all__ = ["SimArm", "sim_arm", "sim_arms"]


class SimArm:
    """One simulated PSM. Motion happens in simulated time: `wait` advances the world. Its base
    is where the bench file the controller is given says (`SimOptions.believed_bench`).

    It executes what it is given; wrap it in `SafeArm` (`sim_arms` does) for the command checks.
    Like the dVRK's own controller, it refuses a Cartesian goal its inverse kinematics cannot
    reach within the joint limits (or, for servo_cp, within one servo step).
    """

    def __init__(self, world: SimWorld, name: str) -> None:
        if name not in world.arms:
            raise KeyError(f"no arm {name!r} in the simulator")
        self.world = world
        self.name = name
        self._state = world.arms[name]

    @property
    def T_world_base(self) -> np.ndarray:
        return self._state.T_world_base_believed.copy()

    def operating_state(self) -> OperatingState:
        return OperatingState.ENABLED

    def measured_jp(self) -> np.ndarray:
        return self._state.cable.measured(self._state.motion.q, self.world.step_index)

    def setpoint_jp(self) -> np.ndarray:
        return self._state.motion.q.copy()

    def goal_jp(self) -> np.ndarray:
        """Where the current motion ends (6,)."""
        return self._state.motion.goal.copy()

    def measured_cp(self) -> np.ndarray:
        return self._state.T_world_base_believed @ self.world.kinematics.forward(self.measured_jp())

    def setpoint_cp(self) -> np.ndarray:
        """Kinematic pose of the current joint setpoint, T_world_tool (4, 4)."""
        return self._state.T_world_base_believed @ self.world.kinematics.forward(self.setpoint_jp())

    def jaw_measured(self) -> float:
        """The jaw angle as its encoder reports it (rad; `houston.sim.jaw_encoder`)."""
        return self._state.encoder.read(float(self._state.jaw.q[0]), self.world.step_index)

    def _joint(self, q: object) -> CommandResult:
        q_ok = np.asarray(q, dtype=float)
        self._state.motion.set_goal(q_ok)
        return CommandResult(True, sent=q_ok)

    def _cartesian(self, T_world_tool: np.ndarray, servo: bool) -> CommandResult:
        try:
            T = np.asarray(T_world_tool, dtype=float)
            q = self.world.kinematics.inverse(inv_T(self._state.T_world_base_believed) @ T, self.goal_jp())
            q_ok = check_joint_command(q, self.setpoint_jp(), self.world.options.limits, servo=servo)
        except IKError as exc:
            return CommandResult(False, f"pose unreachable: {exc}")
        except CommandRejected as exc:
            return CommandResult(False, exc.reason)
        return self._joint(q_ok)

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint(q)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint(q)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian(T_world_tool, servo=True)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian(T_world_tool, servo=False)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        angle = float(angle_rad)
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


def sim_arm(world: SimWorld, name: str) -> SafeArm:
    """One of the world's arms behind the safety layer (the world's limits and workspace)."""
    return SafeArm.on_bench(SimArm(world, name), world.believed_bench, world.kinematics, world.options.limits)


def sim_arms(world: SimWorld) -> dict[str, SafeArm]:
    """Every arm of the world behind the safety layer, by name."""
    return {name: sim_arm(world, name) for name in world.arms}
