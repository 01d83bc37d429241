"""The jaw angle as the LND's encoder reports it: the true angle plus a calibration offset fixed
per robot and noise on every read. Jaws that close on the wire stop short of their closed angle
(`houston.sim.grasp.GraspRule.held_angle_rad`), so the measured angle tells a held wire from
empty jaws, as on the real instrument, but only through this noise. The noise is keyed to the
simulated instant (`houston.sim.instant_noise`), so a read changes nothing about the next."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError
from houston.sim.instant_noise import InstantNoise

__all__ = ["JawEncoder", "JawEncoderConfig"]


@dataclass(frozen=True)
class JawEncoderConfig:
    """Noise of each read (rad, standard deviation) and the largest calibration offset (rad; each
    arm's is drawn once from +-`max_offset_rad` by `robot_seed`)."""

    noise_std_rad: float = float(np.deg2rad(0.5))
    max_offset_rad: float = float(np.deg2rad(1.5))
    robot_seed: int = 11

    def __post_init__(self) -> None:
        for name in ("noise_std_rad", "max_offset_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and 0 <= value <= np.deg2rad(10.0)):
                raise ConfigError(f"jaw_encoder.{name}: must be within 0..0.17 rad, got {value!r}")


class JawEncoder:
    """One arm's jaw encoder: `read(true_angle, step_index)` is what the arm reports (rad)."""

    def __init__(self, config: JawEncoderConfig, arm_index: int, trial_seed: int) -> None:
        robot = np.random.default_rng([config.robot_seed, arm_index])
        self.offset_rad = float(robot.uniform(-1.0, 1.0) * config.max_offset_rad)
        self._noise = config.noise_std_rad
        self._noise_draw = InstantNoise(trial_seed, arm_index, 2)

    def read(self, true_angle_rad: float, step_index: int) -> float:
        """The measured jaw angle (rad) when the jaws are at `true_angle_rad` at the instant
        `step_index` (the world's physics step)."""
        noise = float(self._noise_draw.normal(step_index, 1)[0]) * self._noise
        return float(true_angle_rad) + self.offset_rad + noise
