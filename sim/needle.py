"""Curved suture needles: geometry (3/8 circle arcs of wire), tube meshes and the catalogue.

Needle frame: circle centre at the origin, needle plane z = 0 (normal +z); the sharp tip is at
arc angle 0, i.e. (r, 0, 0), and the arc runs counter-clockwise to the swaged tail at
`arc_rad`. Metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from houston.core.errors import ConfigError

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "DARK_STEEL",
    "NEEDLES",
    "STEEL",
    "TRAINING_NEEDLE",
    "NeedleAppearance",
    "NeedleSpec",
    "needle_by_id",
]


@dataclass(frozen=True)
class NeedleAppearance:
    """Surface appearance: base colour (RGBA, 0..1) and specular strength (0..1)."""

    rgba: tuple[float, float, float, float] = (0.66, 0.67, 0.69, 1.0)
    specular: float = 1.0


STEEL = NeedleAppearance()
DARK_STEEL = NeedleAppearance(rgba=(0.38, 0.38, 0.40, 1.0), specular=0.7)


@dataclass(frozen=True)
class NeedleSpec:
    """A needle: circle radius (m), wire diameter (m), arc as a fraction of the circle, appearance."""

    radius_m: float = 0.0125
    wire_diameter_m: float = 0.0008
    arc_fraction: float = 3 / 8
    appearance: NeedleAppearance = STEEL
    mass_kg: float = 0.0005

    def __post_init__(self) -> None:
        if not (np.isfinite(self.radius_m) and 0.002 <= self.radius_m <= 0.05):
            raise ConfigError(f"needle.radius_m: must be within 0.002..0.05 m, got {self.radius_m!r}")
        if not (np.isfinite(self.wire_diameter_m) and 0 < self.wire_diameter_m < self.radius_m):
            raise ConfigError(f"needle.wire_diameter_m: must be in (0, radius), got {self.wire_diameter_m!r}")
        if not 0 < self.arc_fraction < 1:
            raise ConfigError(f"needle.arc_fraction: must be in (0, 1), got {self.arc_fraction!r}")
        if self.mass_kg <= 0:
            raise ConfigError("needle.mass_kg: must be positive")

    @property
    def arc_rad(self) -> float:
        """Angle (rad) the arc spans."""
        return 2 * np.pi * self.arc_fraction

    def point(self, angle_rad: float | np.ndarray) -> np.ndarray:
        """Centreline point(s) (..., 3) at arc angle(s), needle frame."""
        a = np.asarray(angle_rad, dtype=float)
        return np.stack([self.radius_m * np.cos(a), self.radius_m * np.sin(a), np.zeros_like(a)], -1)

    def tangent(self, angle_rad: float | np.ndarray) -> np.ndarray:
        """Unit tangent(s) (..., 3) pointing from tip toward tail, needle frame."""
        a = np.asarray(angle_rad, dtype=float)
        return np.stack([-np.sin(a), np.cos(a), np.zeros_like(a)], -1)

    def centreline(self, n: int = 64) -> np.ndarray:
        """(n, 3) evenly spaced centreline points from tip to tail, needle frame."""
        return self.point(np.linspace(0.0, self.arc_rad, n))

    def mesh(self, segments: int = 96, sides: int = 10) -> trimesh.Trimesh:
        """Closed tube mesh of the wire in the needle frame, faces wound outward."""
        import trimesh  # its import (with scipy's) is most of a bare `houston` start-up

        angles = np.linspace(0.0, self.arc_rad, segments + 1)
        centres = self.point(angles)
        radial = centres / self.radius_m
        normal = np.array([0.0, 0.0, 1.0])
        phi = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
        r_wire = self.wire_diameter_m / 2
        ring = np.cos(phi)[None, :, None] * radial[:, None, :] + np.sin(phi)[None, :, None] * normal
        vertices = (centres[:, None, :] + r_wire * ring).reshape(-1, 3)
        faces = []
        for i in range(segments):
            for j in range(sides):
                a, b = i * sides + j, i * sides + (j + 1) % sides
                c, d = a + sides, b + sides
                faces += [(a, c, b), (b, c, d)]
        tip_idx, tail_idx = len(vertices), len(vertices) + 1
        vertices = np.vstack([vertices, centres[0], centres[-1]])
        last = segments * sides
        for j in range(sides):
            faces.append((tip_idx, j, (j + 1) % sides))
            faces.append((tail_idx, last + (j + 1) % sides, last + j))
        return trimesh.Trimesh(vertices=vertices, faces=np.array(faces), process=False)


NEEDLES: dict[int, NeedleSpec] = {
    1: NeedleSpec(radius_m=0.0125),
    2: NeedleSpec(radius_m=0.0175),
    3: NeedleSpec(radius_m=0.0125, appearance=DARK_STEEL),
    4: NeedleSpec(radius_m=0.0075),
}


TRAINING_NEEDLE = NEEDLES[1]  # the needle the networks were trained on, and a lab labels by default


def needle_by_id(needle_id: int) -> NeedleSpec:
    """The catalogue needle `needle_id` (1: training needle; 2-4: unseen in training)."""
    try:
        return NEEDLES[needle_id]
    except KeyError:
        raise ConfigError(f"needle: unknown id {needle_id!r}; expected one of {sorted(NEEDLES)}") from None
