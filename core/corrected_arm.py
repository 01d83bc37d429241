"""An arm that knows where it is: every joint and pose it reports, and every one it is sent to,
goes through its joint correction (`houston.core.joint_correction`).

`CorrectedArm` wraps any arm (simulated, on the bus, behind the safety layer): `measured_jp` and
`setpoint_jp` are the corrected joints, `measured_cp` their forward kinematics, and a command's
joints (or pose, through the inverse kinematics from the corrected joints) become the encoder
joints that put the joints there. They go to the wrapped arm as a joint command (move or servo,
as asked), so its checks (limits, step, workspace) see what is really sent; a pose sent on would
let the arm's own inverse kinematics pick another solution, whose offset is another.

The direction each joint last moved (the backlash's side) is the sign of each command's change
per joint, unknown (0) until a joint has been commanded; a joint asked to move by less than its
band (either side would carry it past where it is) stays where it is.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from houston.core.errors import CommandRejected, ConfigError, IKError
from houston.core.interfaces import Arm, ArmWrapper, CommandResult
from houston.core.joint_correction import ArmCorrection, JointCorrections
from houston.core.psm import PsmKinematics
from houston.core.transforms import inv_T

__all__ = ["BASE_TOLERANCE_M", "CorrectedArm", "corrected_arms"]

# How far the arm's base may be from the one its correction was fitted with (m, and rad on
# each rotation entry) before the pair is refused: they belong together.
BASE_TOLERANCE_M = 1e-6
# A joint change smaller than this (rad, m) leaves that joint's last-move direction as it was.
_STILL = 1e-9
# Tries at the backlash's side of a move before a joint caught inside its band stays put.
_SIDE_TRIES = 4


class CorrectedArm(ArmWrapper):
    """`arm` seen and driven through `correction` on `kinematics`; ConfigError if the arm's base
    is not the one the correction was fitted with."""

    def __init__(self, arm: Arm, correction: ArmCorrection, kinematics: PsmKinematics) -> None:
        super().__init__(arm)
        if np.max(np.abs(arm.T_world_base - correction.T_world_base)) > BASE_TOLERANCE_M:
            raise ConfigError(
                f"{arm.name}: the joint correction was fitted with another base than the bench file's; "
                "use the bench file `houston calibrate --correction` wrote beside it"
            )
        self.correction = correction
        self.kinematics = kinematics
        self.direction = np.zeros(6)

    def measured_jp(self) -> np.ndarray:
        return self.correction.true_joints(self._arm.measured_jp(), self.direction)

    def setpoint_jp(self) -> np.ndarray:
        return self.correction.true_joints(self._arm.setpoint_jp(), self.direction)

    def measured_cp(self) -> np.ndarray:
        return self._arm.T_world_base @ self.kinematics.forward(self.measured_jp())

    def _encoders(self, q_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The encoder joints (6,) that put the joints at `q_true` (6,), and the directions (6,)
        that move has."""
        start = self._arm.setpoint_jp()
        direction = self.direction.copy()
        q = self.correction.encoder_for(q_true, direction)
        for _ in range(_SIDE_TRIES):  # the move's own direction decides the backlash's side
            moved = q - start
            side = np.where(np.abs(moved) > _STILL, np.sign(moved), self.direction)
            if np.array_equal(side, direction):
                return q, direction
            direction = side
            q = self.correction.encoder_for(q_true, direction)
        # A joint whose wanted place lies within its backlash band from where it is: either side
        # of the band puts it past the start, so it stays where it is.
        moved = q - start
        side = np.where(np.abs(moved) > _STILL, np.sign(moved), self.direction)
        q = np.where(side == direction, q, start)
        return q, np.where(side == direction, direction, self.direction)

    def _joints_of(self, T_world_tool: np.ndarray) -> np.ndarray:
        return self.kinematics.inverse(inv_T(self._arm.T_world_base) @ T_world_tool, self.setpoint_jp())

    def _sent(self, result: CommandResult, direction: np.ndarray) -> CommandResult:
        if result.accepted:
            self.direction = direction
        return result

    def _joint_command(self, q: np.ndarray, servo: bool) -> CommandResult:
        try:
            q_true = np.asarray(q, dtype=float)
            if q_true.shape != (6,) or not np.all(np.isfinite(q_true)):
                raise CommandRejected(f"joint command must be 6 finite numbers, got {q!r}")
            encoders, direction = self._encoders(q_true)
        except CommandRejected as exc:
            return CommandResult(False, exc.reason)
        send = self._arm.servo_jp if servo else self._arm.move_jp
        return self._sent(send(encoders), direction)

    def _pose_command(self, T_world_tool: np.ndarray, servo: bool) -> CommandResult:
        try:
            T = np.asarray(T_world_tool, dtype=float)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise CommandRejected("pose command must be a finite 4 x 4 matrix")
            encoders, direction = self._encoders(self._joints_of(T))
        except IKError as exc:
            return CommandResult(False, f"pose unreachable: {exc}")
        except CommandRejected as exc:
            return CommandResult(False, exc.reason)
        send = self._arm.servo_jp if servo else self._arm.move_jp
        return self._sent(send(encoders), direction)

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint_command(q, servo=True)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint_command(q, servo=False)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._pose_command(T_world_tool, servo=True)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._pose_command(T_world_tool, servo=False)


def corrected_arms(
    arms: Mapping[str, Arm], corrections: JointCorrections, kinematics: PsmKinematics
) -> dict[str, Arm]:
    """Each of `arms` behind its correction in `corrections`; ConfigError naming an arm the
    corrections do not hold, or one fitted with another base."""
    missing = sorted(set(arms) - set(corrections.arms))
    if missing:
        raise ConfigError(f"the joint correction holds no entry for {', '.join(missing)}")
    return {name: CorrectedArm(arm, corrections.arms[name], kinematics) for name, arm in arms.items()}
