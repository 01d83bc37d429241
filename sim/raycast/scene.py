"""The bench as analytic shapes for the ray caster: the table top, each PSM's shaft, wrist and
jaws posed from its true joints, the needle at its true pose, and clutter on the drape.

Poses and sizes come from the simulator's state (a `DrawnWorld`, as `SimWorld` is: the arms' base
poses, true joints and jaw angles, the needle's pose and spec, the table size), the DH table and
the one tool model (`houston.core.tool.LND`: the shaft's diameter and length, the wrist balls'
radii, the jaws' length, width and thickness); the renderer draws that tool its own way: the shaft
as a capped cylinder, each wrist ball as a pin on its joint axis as long as the ball is wide with a
clevis between the two, each jaw tapered toward its tip.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from houston.core.dh import PSM_LND_DH, TOOLTIP_R
from houston.core.errors import ConfigError
from houston.core.tool import LND, LND_JAW
from houston.core.transforms import make_T, rot_x, rot_y, rot_z
from houston.core.urdf import dh_link_transform, shaft_sign
from houston.sim.needle import NeedleSpec
from houston.sim.raycast.drape import DrapeSpec, DrapeTexture, drape_texture
from houston.sim.raycast.geometry import ConvexPolyhedron, Cylinder, NeedleArc, Shape, Sphere, TableTop
from houston.sim.raycast.plate import PLATE_MATERIAL, PlateTexture, plate_shape
from houston.sim.raycast.shading import Material
from houston.sim.render_interface import DrawnWorld

__all__ = [
    "CLEVIS_RADIUS_M",
    "CLUTTER_SHAPES",
    "JAW_TIP_SCALE",
    "SHAFT_PIECES",
    "ClutterSpec",
    "Part",
    "RaycastScene",
    "ToolMaterials",
    "build_scene",
    "needle_shape",
    "scene_drape",
    "tool_shapes",
]

# Radius (m) of the clevis drawn between the wrist's pitch and yaw pins (the tool model has none).
CLEVIS_RADIUS_M = 0.0016
# Jaw taper: a jaw's width (along x) and thickness (along y) at its tip, as fractions of the tool
# model's (`LND_JAW.width_m`, `LND_JAW.thickness_m`), which it has at the hinge.
JAW_TIP_SCALE = (0.52, 0.42)
# The shaft is cast as this many pieces, so that each piece's bounding sphere culls well.
SHAFT_PIECES = 10


class Part(IntEnum):
    """What a shape is, for shading and for the needle mask."""

    TABLE = 0
    NEEDLE = 1
    JAW = 2
    WRIST = 3
    SHAFT = 4
    CLUTTER = 5
    PLATE = 6


@dataclass(frozen=True)
class ClutterSpec:
    """An object lying on the drape: `kind` (a `CLUTTER_SHAPES` name), size (m), position on the
    table (x, y) (m), heading (rad) and material."""

    kind: str
    size_m: float
    xy_m: tuple[float, float]
    yaw_rad: float
    material: Material

    def __post_init__(self) -> None:
        if self.kind not in CLUTTER_SHAPES:
            raise ConfigError(
                f"clutter.kind: unknown {self.kind!r}; expected one of {sorted(CLUTTER_SHAPES)}"
            )
        if self.size_m <= 0:
            raise ConfigError("clutter.size_m: must be positive")


def _ball(c: ClutterSpec) -> Shape:
    return Sphere(np.array([*c.xy_m, c.size_m / 2]), c.size_m / 2)


def _lying(c: ClutterSpec, radius_m: float, length_m: float) -> Shape:
    """A cylinder lying on the table along its heading."""
    T = make_T(rot_z(c.yaw_rad) @ rot_y(np.pi / 2), np.array([*c.xy_m, radius_m]))
    return Cylinder(T, radius_m, -length_m / 2, length_m / 2)


def _roll(c: ClutterSpec) -> Shape:
    """A gauze roll or tube: as long as `size_m`, a third as thick."""
    return _lying(c, c.size_m / 6, c.size_m)


def _rod(c: ClutterSpec) -> Shape:
    """A thin rod (another instrument, a suture packet's wire): twice `size_m` long, a 40th of
    that thick."""
    return _lying(c, c.size_m / 40, 2 * c.size_m)


def _block(c: ClutterSpec) -> Shape:
    """A sponge or box: `size_m` long, 0.6 as wide, 0.4 as high."""
    half = np.array([c.size_m / 2, 0.3 * c.size_m, 0.2 * c.size_m])
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (0, 2)]) * half
    R = rot_z(c.yaw_rad)
    return ConvexPolyhedron(corners @ R.T + np.array([*c.xy_m, 0.0]))


CLUTTER_SHAPES: dict[str, Callable[[ClutterSpec], Shape]] = {
    "ball": _ball,
    "roll": _roll,
    "rod": _rod,
    "block": _block,
}


@dataclass(frozen=True)
class ToolMaterials:
    """Materials of a PSM's tool: jaws, wrist and shaft."""

    jaw: Material
    wrist: Material
    shaft: Material


@dataclass(frozen=True)
class RaycastScene:
    """Shapes with their parts and materials; the drape's texture; the index of the needle's shape
    (-1 without one); the calibration plate's faces where one is held (its shape's part PLATE)."""

    shapes: tuple[Shape, ...]
    parts: tuple[Part, ...]
    materials: tuple[Material, ...]
    drape: DrapeTexture
    needle_index: int
    plate: PlateTexture | None = None

    @property
    def needle(self) -> NeedleArc | None:
        """The needle's shape (none without one)."""
        shape = self.shapes[self.needle_index] if self.needle_index >= 0 else None
        return shape if isinstance(shape, NeedleArc) else None

    @property
    def table_index(self) -> int:
        """Index of the table top (-1 without one)."""
        return self.parts.index(Part.TABLE) if Part.TABLE in self.parts else -1

    @property
    def plate_index(self) -> int:
        """Index of the calibration plate (-1 without one)."""
        return self.parts.index(Part.PLATE) if Part.PLATE in self.parts else -1


def _jaw_points(side: float) -> np.ndarray:
    """Corners (8, 3) of a jaw in its frame: hinge at z = 0, tip at the jaw length, on the `side`
    (+1 or -1) of the y = 0 plane."""
    corners = []
    width_scale, thickness_scale = JAW_TIP_SCALE
    for z, half_w, t in (
        (0.0, LND_JAW.width_m / 2, LND_JAW.thickness_m),
        (LND_JAW.length_m, width_scale * LND_JAW.width_m / 2, thickness_scale * LND_JAW.thickness_m),
    ):
        corners += [(-half_w, 0.0, z), (half_w, 0.0, z), (half_w, side * t, z), (-half_w, side * t, z)]
    return np.array(corners)


def _moved(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


def tool_shapes(T_world_base: np.ndarray, q: np.ndarray, jaw_rad: float) -> list[tuple[Shape, Part]]:
    """Shapes of one PSM's tool at true joints q (6,) and jaw opening `jaw_rad` (rad; each jaw
    turns by half of it about the control point's x, as the simulator turns them)."""
    frames = []
    T = np.asarray(T_world_base, dtype=float)
    for joint, value in zip(PSM_LND_DH, q, strict=True):
        T = T @ dh_link_transform(joint, float(value))
        frames.append(T)
    T_roll, T_pitch, T_yaw = frames[3], frames[4], frames[5]
    ends = np.linspace(0.0, shaft_sign(PSM_LND_DH) * LND.shaft_length_m, SHAFT_PIECES + 1)
    shaft = [Cylinder(T_roll, LND.shaft_diameter_m / 2, a, b) for a, b in itertools.pairwise(ends)]
    yaw_offset = PSM_LND_DH[5].a_m
    clevis = Cylinder(T_pitch @ make_T(rot_y(np.pi / 2)), CLEVIS_RADIUS_M, 0.0, yaw_offset)
    # Each wrist ball of the model as a pin along its joint's axis (z), as long as the ball is wide.
    pitch_r, yaw_r = LND.wrist_pitch_radius_m, LND.wrist_yaw_radius_m
    pitch_pin = Cylinder(T_pitch, pitch_r, -pitch_r, pitch_r)
    yaw_pin = Cylinder(T_yaw, yaw_r, -yaw_r, yaw_r)
    T_cp = T_yaw @ make_T(TOOLTIP_R)
    half = max(float(jaw_rad), 0.0) / 2
    jaws = [
        ConvexPolyhedron(_moved(T_cp @ make_T(rot_x(sign * half)), _jaw_points(-sign)))
        for sign in (1.0, -1.0)
    ]
    return [
        *((piece, Part.SHAFT) for piece in shaft),
        (clevis, Part.WRIST),
        (pitch_pin, Part.WRIST),
        (yaw_pin, Part.WRIST),
        *((jaw, Part.JAW) for jaw in jaws),
    ]


def needle_shape(needle: NeedleSpec, T_world_needle: np.ndarray, taper_m: float) -> NeedleArc:
    """The needle's wire at its pose (4, 4), its point tapered over `taper_m` (m)."""
    return NeedleArc(T_world_needle, needle.radius_m, needle.wire_diameter_m / 2, needle.arc_rad, taper_m)


def build_scene(
    world: DrawnWorld,
    tools: ToolMaterials,
    needle_material: Material,
    needle_taper_m: float,
    drape: DrapeTexture,
    drape_roughness: float,
    clutter: tuple[ClutterSpec, ...],
) -> RaycastScene:
    """The shapes of `world` as it truly is now (true joints, jaw angles, needle pose and the
    calibration plate held); the table's material takes its colour from the drape texture."""
    half_x, half_y = (s / 2 for s in world.bench.world.table_size_m)
    shapes: list[Shape] = [TableTop(half_x, half_y)]
    parts, materials = [Part.TABLE], [Material((0.5, 0.5, 0.5), 0.0, drape_roughness)]
    by_part = {Part.JAW: tools.jaw, Part.WRIST: tools.wrist, Part.SHAFT: tools.shaft}
    for arm in world.arms.values():
        for shape, part in tool_shapes(arm.T_world_base, arm.q_true, arm.jaw_rad):
            shapes.append(shape)
            parts.append(part)
            materials.append(by_part[part])
    for item in clutter:
        shapes.append(CLUTTER_SHAPES[item.kind](item))
        parts.append(Part.CLUTTER)
        materials.append(item.material)
    plate = None
    if world.plate is not None:
        T_world_target = world.T_world_plate()
        plate = PlateTexture(world.plate, T_world_target)
        shapes.append(plate_shape(world.plate, T_world_target))
        parts.append(Part.PLATE)
        materials.append(PLATE_MATERIAL)
    shapes.append(needle_shape(world.needle, world.T_world_needle(), needle_taper_m))
    parts.append(Part.NEEDLE)
    materials.append(needle_material)
    return RaycastScene(tuple(shapes), tuple(parts), tuple(materials), drape, len(shapes) - 1, plate)


def scene_drape(world: DrawnWorld, spec: DrapeSpec) -> DrapeTexture:
    """The drape texture `spec` over this world's table."""
    half_x, half_y = (s / 2 for s in world.bench.world.table_size_m)
    return drape_texture(spec, half_x, half_y)
