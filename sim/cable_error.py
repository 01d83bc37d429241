"""Cable-driven positioning error: where the tool really is versus what the encoders report.

Per joint, true = encoder + bias(configuration) + backlash(direction of motion); the reported
(measured) joints are the encoder values plus noise. Cameras see the true pose.

Magnitudes (defaults): bias up to 0.012 rad on the outer yaw and 0.08 rad on the outer pitch,
1.5 mm on insertion, 4.1 deg on roll and 4.9 deg on the wrist joints; backlash bands a tenth
of the bias on the outer joints (the outer pitch's 0.008 rad is a 1.3 mm dead band at the jaws:
a visual correction that reverses loses about a millimetre) and half of it on the wrist; encoder
noise of 0.014-0.07 deg. At the tool tip that is a median error of 3.3 mm and
4.6 deg (90th percentile 6.8 mm, 6.9 deg) over the bench workspace, the "few millimetres and
degrees" reported for the dVRK, and mostly along world y (median 2.9 mm, against 0.67 mm along
x and 0.8 mm in height): the outer pitch moves the tip along y, the outer yaw and insertion
along x and in height. Why this shape and scale: the paper's Open Loop baseline (perception,
geometry and IK, no visual correction of the grasp; `houston eval single --methods
open_loop`) then succeeds about as often as on the real robot (50% in the paper) and misses
along y as it did there. The runs that set it are in docs/calibration.md.
The bias field is fixed per robot (`robot_seed`): the same configuration has the same bias on
every trial, as on a real arm; backlash state and noise come from the trial seed, and the noise
of a read from the simulated instant too (`houston.sim.instant_noise`): reading the encoders
changes nothing about what is read next.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError
from houston.sim.instant_noise import InstantNoise

__all__ = ["CableErrorConfig", "CableErrorModel"]

# Joint-space length scales of the bias field: radians for revolute joints, metres for insertion.
_JOINT_SCALE = np.array([1.0, 1.0, 0.05, 1.0, 1.0, 1.0])
# The backlash's resting place is drawn in a stream of its own, beside the encoder noise.
_BACKLASH_SALT = 3


def _six(name: str, value: tuple[float, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ConfigError(f"cable_error.{name}: expected 6 non-negative numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class CableErrorConfig:
    """Magnitudes of the cable-driven error per joint (rad, or m for insertion)."""

    bias_amplitude: tuple[float, ...] = (0.012, 0.08, 0.0015, 0.072, 0.086, 0.086)
    backlash_width: tuple[float, ...] = (0.0012, 0.008, 0.00015, 0.036, 0.043, 0.043)
    encoder_noise_std: tuple[float, ...] = (2.5e-4, 2.5e-4, 2.5e-5, 1.25e-3, 1.25e-3, 1.25e-3)
    bias_terms: int = 3
    bias_length_scale: float = 0.6
    robot_seed: int = 7
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("bias_amplitude", "backlash_width", "encoder_noise_std"):
            _six(name, getattr(self, name))
        if self.bias_terms < 1:
            raise ConfigError("cable_error.bias_terms: must be >= 1")
        if not self.bias_length_scale > 0:
            raise ConfigError("cable_error.bias_length_scale: must be positive")

    def scaled(self, factor: float) -> CableErrorConfig:
        """The same model with bias, backlash and noise multiplied by `factor` (>= 0, else
        ConfigError)."""
        if not (np.isfinite(factor) and factor >= 0):
            raise ConfigError(f"--cable-scale must be a non-negative number, got {factor}")
        return CableErrorConfig(
            tuple(float(v) * factor for v in self.bias_amplitude),
            tuple(float(v) * factor for v in self.backlash_width),
            tuple(float(v) * factor for v in self.encoder_noise_std),
            self.bias_terms,
            self.bias_length_scale,
            self.robot_seed,
            self.enabled and factor > 0,
        )


class CableErrorModel:
    """Stateful error of one arm; call `true_joints` every time step with the encoder joints."""

    def __init__(self, config: CableErrorConfig, arm_index: int, trial_seed: int) -> None:
        self.config = config
        robot_rng = np.random.default_rng([config.robot_seed, arm_index])
        k = config.bias_terms
        self._amplitude = _six("bias_amplitude", config.bias_amplitude)
        self._width = _six("backlash_width", config.backlash_width)
        self._noise = _six("encoder_noise_std", config.encoder_noise_std)
        self._freq = robot_rng.normal(size=(6, k, 6)) / (config.bias_length_scale * _JOINT_SCALE)
        self._phase = robot_rng.uniform(0, 2 * np.pi, size=(6, k))
        self._weight = robot_rng.uniform(-1, 1, size=(6, k + 1))
        self._weight /= np.abs(self._weight).sum(axis=1, keepdims=True)
        self._noise_draw = InstantNoise(trial_seed, arm_index, 1)
        self._play: np.ndarray | None = None

    def bias(self, q_enc: np.ndarray) -> np.ndarray:
        """Configuration-dependent offset (6,) at encoder joints q_enc; |bias| <= amplitude."""
        if not self.config.enabled:
            return np.zeros(6)
        waves = np.sin(np.einsum("jkd,d->jk", self._freq, q_enc) + self._phase)
        return self._amplitude * (self._weight[:, 0] + np.sum(self._weight[:, 1:] * waves, axis=1))

    def reset(self, q_enc: np.ndarray, step_index: int = 0) -> None:
        """Start at q_enc with the backlash resting at a random place in its band, drawn for the
        instant `step_index` (the world's physics step)."""
        if self.config.enabled:
            offset = (self._noise_draw.uniform(step_index, 6, salt=_BACKLASH_SALT) - 0.5) * self._width
        else:
            offset = 0.0
        self._play = np.asarray(q_enc, dtype=float) + offset

    def true_joints(self, q_enc: np.ndarray) -> np.ndarray:
        """Where the joints really are (6,) after the motor moved to q_enc."""
        q_enc = np.asarray(q_enc, dtype=float)
        if self._play is None:
            self.reset(q_enc)
        assert self._play is not None
        half = self._width / 2 if self.config.enabled else np.zeros(6)
        self._play = np.clip(self._play, q_enc - half, q_enc + half)
        return self._play + self.bias(q_enc)

    def measured(self, q_enc: np.ndarray, step_index: int) -> np.ndarray:
        """What the encoders report (6,) at the instant `step_index` (the world's physics step):
        q_enc plus that instant's noise, the same however often it is read."""
        noise = self._noise_draw.normal(step_index, 6) * self._noise if self.config.enabled else 0.0
        return np.asarray(q_enc, dtype=float) + noise
