"""Approaching every pose from one side in each joint, so that the cables' play sits the same way
each time (`TakeUpArm`).

A cable-driven joint lags its motor by up to half its backlash band, on the side it came from:
two visits of one pose from opposite sides put the jaws a millimetre apart (the PSM's outer pitch
alone). An arm sent first to `q - excursion` and then to `q` arrives at `q` moving in +1 in every
joint, by more than any band, whatever it did before: the play then sits at the same edge of
every band on every visit, and what is left between the encoders and the jaws is a smooth
function of where the arm is. The robot's own probing of the wire (`houston.control.wire_probe`)
and the placements of its self-collected demonstrations (`houston.server.datasets.
self_demonstrations`) go through it, so the wire they found and the offsets they label are seen
with the same play.

Joints (6,) rad, and m for the insertion (`houston.core.psm`); poses T_world_tool (4, 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from houston.core.errors import ConfigError, IKError
from houston.core.interfaces import Arm, ArmWrapper, CommandResult
from houston.core.psm import PsmKinematics
from houston.core.transforms import inv_T

__all__ = ["TakeUpArm", "TakeUpConfig"]


def _excursion() -> tuple[float, ...]:
    # About twice the simulated arm's backlash bands (houston.sim.cable_error): outer yaw, pitch,
    # insertion (whose 1 mm also lifts the jaws), roll, wrist pitch, wrist yaw.
    return (0.003, 0.016, 0.001, 0.07, 0.09, 0.09)


@dataclass(frozen=True)
class TakeUpConfig:
    """How far each joint (6,) backs off before every final approach (rad, m for the
    insertion: larger than the joint's backlash band, so every approach ends moving +1 by more
    than the band), and how long (robot seconds) the back-off may take."""

    excursion: tuple[float, ...] = field(default_factory=_excursion)
    timeout_s: float = 5.0

    def __post_init__(self) -> None:
        value = np.asarray(self.excursion, dtype=float)
        if value.shape != (6,) or not np.all(np.isfinite(value)) or np.any(value < 0) or np.any(value > 0.1):
            raise ConfigError(f"takeup.excursion: expected 6 numbers within 0..0.1, got {self.excursion!r}")
        if not (np.isfinite(self.timeout_s) and self.timeout_s > 0):
            raise ConfigError(f"takeup.timeout_s: must be positive, got {self.timeout_s!r}")

    def with_lift(self, insertion_m: float) -> TakeUpConfig:
        """The same back-off with the insertion's taken to at least `insertion_m` (m): the
        approach then also comes down onto the pose along the shaft from that far back."""
        excursion = list(self.excursion)
        excursion[2] = max(excursion[2], float(insertion_m))
        return TakeUpConfig(tuple(excursion), self.timeout_s)


class TakeUpArm(ArmWrapper):
    """An arm whose `move_cp` and `move_jp` go first to the goal's joints less the excursion
    (waiting until it is there) and then to the goal: the caller's `wait` waits for the last
    leg. Servo commands, the jaw and every state pass through."""

    def __init__(self, arm: Arm, kinematics: PsmKinematics, config: TakeUpConfig | None = None) -> None:
        super().__init__(arm)
        self.kinematics = kinematics
        self.config = config or TakeUpConfig()

    def joints_for(self, T_world_tool: np.ndarray) -> np.ndarray:
        """The joints (6,) that put the tool at `T_world_tool` (4, 4), from where it is now;
        IKError if none does."""
        T_base_tool = inv_T(self._arm.T_world_base) @ np.asarray(T_world_tool, dtype=float)
        return self.kinematics.inverse(T_base_tool, self._arm.setpoint_jp())

    def move_jp(self, q: np.ndarray) -> CommandResult:
        goal = np.asarray(q, dtype=float)
        back = self._arm.move_jp(goal - np.asarray(self.config.excursion))
        if not back.accepted:
            return back
        self._arm.wait(self.config.timeout_s)
        return self._arm.move_jp(goal)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        try:
            q = self.joints_for(T_world_tool)
        except IKError as exc:
            return CommandResult(False, f"pose unreachable: {exc}")
        return self.move_jp(q)
