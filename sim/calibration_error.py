"""Camera-to-robot calibration error: where a camera really is versus the pose it was
calibrated at (the bench file's pose, which is what the controller is told).

The paper calibrates the cameras to the arms once, statically; such a calibration is good to a
few millimetres, worst along the camera's viewing axis (depth is what a calibration target pins
down least). The error is a rigid offset of each camera rig (the stereo pair moves as one), fixed
per setup (`setup_seed`) like the arms' cable bias: every trial of a session sees the same one.
The simulator renders from the true pose; the camera interface reports the calibrated one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import make_T, so3_exp

__all__ = ["CameraCalibrationError"]


@dataclass(frozen=True)
class CameraCalibrationError:
    """Standard deviations of the offset of each camera from its calibrated pose, in the camera's
    optical frame: along its viewing axis (z) and across it (x, y), in m; rotation about each
    axis, in rad. `setup_seed` fixes the draw for a setup."""

    along_axis_m: float = 0.0015
    across_axis_m: float = 0.0005
    rotation_rad: float = 0.001
    setup_seed: int = 11

    def __post_init__(self) -> None:
        for name in ("along_axis_m", "across_axis_m", "rotation_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"camera_calibration.{name}: must be a non-negative number, got {value}")

    def T_calibrated_true(self, rig_index: int) -> np.ndarray:
        """The true pose (4, 4) of camera rig `rig_index` in the frame it was calibrated at."""
        rng = np.random.default_rng([self.setup_seed, rig_index])
        p = rng.normal(size=3) * np.array([self.across_axis_m, self.across_axis_m, self.along_axis_m])
        R = so3_exp(rng.normal(size=3) * self.rotation_rad)
        return make_T(R, p)

    def scaled(self, factor: float) -> CameraCalibrationError:
        """The same error with every standard deviation multiplied by `factor`."""
        return CameraCalibrationError(
            self.along_axis_m * factor,
            self.across_axis_m * factor,
            self.rotation_rad * factor,
            self.setup_seed,
        )
