"""What a renderer of the bench is given and gives back: the simulator's state that it draws
(`DrawnWorld`, of which `DrawnArm` is one arm), the view it returns (`RenderResult`) and the
renderer itself (`Renderer`).

`houston.sim.world.SimWorld` is a `DrawnWorld`. The renderers (`houston.sim.renderers`,
`houston.sim.raycast`) are written against these protocols and import no world, so that the world
is given its renderer, or looks one up in the registry, with its imports going one way:
world -> renderers -> this module.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.interfaces import Roi
from houston.sim.calib_plate import HeldPlate
from houston.sim.needle import NeedleSpec
from houston.sim.pinhole import CameraModel

__all__ = ["DrawnArm", "DrawnWorld", "RenderResult", "Renderer"]


@dataclass(frozen=True)
class RenderResult:
    """One rendered view: RGB (H, W, 3) uint8, z-depth (H, W) float32 m, needle mask (H, W) bool,
    and the window of the camera's image it shows."""

    rgb: np.ndarray
    depth_m: np.ndarray
    needle_mask: np.ndarray
    roi: Roi


class DrawnArm(Protocol):
    """One PSM as a renderer reads it, as it truly is."""

    @property
    def T_world_base(self) -> np.ndarray:
        """Where its base is (4, 4), world frame (m)."""
        ...

    @property
    def q_true(self) -> np.ndarray:
        """Its joints (6,) (rad, m)."""
        ...

    @property
    def jaw_rad(self) -> float:
        """Its jaw angle (rad): the angle between the two jaws."""
        ...


class DrawnWorld(Protocol):
    """The simulator's state as a renderer reads it, as it truly is now."""

    @property
    def bench(self) -> BenchConfig:
        """The bench (its table size and workspace centre, m)."""
        ...

    @property
    def arms(self) -> Mapping[str, DrawnArm]:
        """Each arm, by name."""
        ...

    @property
    def needle(self) -> NeedleSpec:
        """The needle's shape."""
        ...

    @property
    def plate(self) -> HeldPlate | None:
        """The calibration plate held (none: no plate)."""
        ...

    def T_world_needle(self) -> np.ndarray:
        """The needle's pose (4, 4), world frame (m)."""
        ...

    def T_world_plate(self) -> np.ndarray:
        """The held plate's target pose (4, 4), world frame (m)."""
        ...

    def render_model(self, model: CameraModel, roi: Roi | None = None) -> RenderResult:
        """pybullet's own drawing of this state through `model` (or its window `roi`)."""
        ...


class Renderer(Protocol):
    """Draws a world's current state through a camera model (or its window `roi`); `seed` picks
    the appearance of a renderer that randomises it, `frame` (none: the seed's) its sensor noise."""

    name: str

    def render(
        self,
        world: DrawnWorld,
        model: CameraModel,
        roi: Roi | None = None,
        seed: int = 0,
        frame: int | None = None,
    ) -> RenderResult: ...
