"""`SimCamera`: the camera interface on the in-process simulator (RGB only, as a real camera)."""

from __future__ import annotations

import numpy as np

from houston.core.interfaces import CameraImage, CameraInfo, Roi
from houston.sim.world import SimWorld

__all__ = ["SimCamera"]


class SimCamera:
    """One simulated camera (`stereo_left`, `stereo_right` or `overhead`)."""

    def __init__(self, world: SimWorld, name: str) -> None:
        if name not in world.cameras:
            raise KeyError(f"no camera {name!r}; expected one of {sorted(world.cameras)}")
        self.world = world
        self.name = name
        self._model = world.cameras[name]

    @property
    def info(self) -> CameraInfo:
        return self._model.info

    @property
    def T_world_camera(self) -> np.ndarray:
        """The calibrated pose (where the camera was calibrated to be), not the true one."""
        return self.world.calibrated_T_world_camera[self.name].copy()

    def read(self, roi: Roi | None = None) -> CameraImage:
        result = self.world.render(self.name, roi)
        return CameraImage(result.rgb, self.world.time_s, self.info.frame_id, result.roi)
