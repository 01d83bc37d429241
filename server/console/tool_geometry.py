"""Meshes of a PSM with the Large Needle Driver for the console: shaft, cannula, wrist and jaws.

The console adds each `ToolPart` mesh once and moves it every refresh to the pose `part_poses`
gives. Every part is rigid and lives in its own frame; the poses are `T_base_part` (4, 4), i.e.
part coordinates into the PSM base frame, whose origin is the remote centre of motion (RCM).
The chain of link frames comes from the project's DH table through `dh_link_transform`, the
same transforms the generated URDF (and so pinocchio's forward kinematics) is built from, and
the shaft, wrist and jaw sizes from the same tool model (`houston.core.tool.LND`), so the
console draws the tool the simulator renders. The cannula and the clevis are the console's own:
the URDF has neither.

Part frames (metres, radians):
- `cannula`: origin at the RCM, z along the shaft pointing out of the patient (away from the
  wrist); the sleeve runs from the RCM outward. It follows outer yaw and pitch, not the roll.
- `shaft`: origin at the wrist-pitch joint, z along the shaft toward the RCM; the tube of the
  model's shaft diameter runs from z = 0 to the model's shaft length, toward and past the RCM.
  It turns with the roll.
- `wrist_pitch`: the wrist-pitch link frame; the model's ball on the pitch joint, at its origin.
- `clevis`: the same frame; the link along its x from the pitch axis to the yaw axis.
- `wrist_yaw`: the wrist-yaw link frame; the model's ball on the yaw (jaw) joint, at its origin.
- `jaw_1`, `jaw_2`: the control-point frame turned about its x axis (the wrist-yaw axis) by
  +jaw/2 and -jaw/2, as the simulator turns the URDF's jaw joints. Each is the model's jaw box:
  z runs along the jaw from the hinge (z = 0) to the tip (z = jaw length), centred on x = 0 and
  y = 0 as in the URDF, so closed jaws (jaw = 0) coincide, as they do in the simulator's render.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from houston.core.dh import PSM_LND_DH, TOOLTIP_R, DhJoint
from houston.core.tool import LND, JawSpec
from houston.core.transforms import make_T, rot_x, rot_y
from houston.core.urdf import dh_link_transform, shaft_sign

if TYPE_CHECKING:
    from houston.core.psm import PsmKinematics

__all__ = [
    "BALL_SUBDIVISIONS",
    "CANNULA_LENGTH_M",
    "CANNULA_RADIUS_M",
    "CANNULA_RGB",
    "CLEVIS_RADIUS_M",
    "JAW_RGB",
    "NEEDLE_SEGMENTS",
    "NEEDLE_SIDES",
    "PART_NAMES",
    "SECTIONS",
    "SHAFT_RGB",
    "WRIST_RGB",
    "ToolPart",
    "needle_tube",
    "part_poses",
    "tool_parts",
]

# The console's own parts (m), which the URDF does not have: the cannula sleeve at the RCM and
# the clevis rod between the two wrist balls.
CANNULA_RADIUS_M = 0.0055
CANNULA_LENGTH_M = 0.03
CLEVIS_RADIUS_M = 0.0017
SECTIONS = 32  # facets around a cylinder
BALL_SUBDIVISIONS = 2  # icosphere subdivisions of a wrist ball (320 triangles)
NEEDLE_SEGMENTS = 96  # facets along a full circle of needle
NEEDLE_SIDES = 10  # facets around the wire

SHAFT_RGB = (118, 120, 128)
CANNULA_RGB = (70, 90, 120)
WRIST_RGB = (150, 152, 160)
JAW_RGB = (205, 208, 214)

PART_NAMES = ("cannula", "shaft", "wrist_pitch", "clevis", "wrist_yaw", "jaw_1", "jaw_2")


@dataclass(frozen=True, eq=False)
class ToolPart:
    """One rigid part: its name, its mesh in the part's own frame (m) and its colour (RGB 0..255).

    The meshes `tool_parts` returns are shared between callers; do not modify them."""

    name: str
    mesh: trimesh.Trimesh
    rgb: tuple[int, int, int]


def _cylinder(radius_m: float, z0: float, z1: float, transform: np.ndarray | None = None) -> trimesh.Trimesh:
    """Closed cylinder along z from z0 to z1 (m), then moved by `transform` (4, 4)."""
    T = make_T(p=np.array([0.0, 0.0, (z0 + z1) / 2]))
    if transform is not None:
        T = transform @ T
    return trimesh.creation.cylinder(radius=radius_m, height=abs(z1 - z0), sections=SECTIONS, transform=T)


def _outward(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """The closed mesh with its faces wound so that the normals point out (positive volume)."""
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _ball(radius_m: float) -> trimesh.Trimesh:
    """Closed sphere of radius `radius_m` (m) about the origin."""
    return _outward(trimesh.creation.icosphere(subdivisions=BALL_SUBDIVISIONS, radius=radius_m))


def _jaw_mesh(jaw: JawSpec) -> trimesh.Trimesh:
    """The jaw box from the hinge (z = 0) to the tip (z = jaw length), centred on x = 0 and y = 0;
    the jaw's own frame, metres."""
    T = make_T(p=np.array([0.0, 0.0, jaw.length_m / 2]))
    return _outward(trimesh.creation.box(extents=(jaw.width_m, jaw.thickness_m, jaw.length_m), transform=T))


@cache
def tool_parts() -> tuple[ToolPart, ...]:
    """The parts of a PSM with the Large Needle Driver (`PART_NAMES` order), built once.

    Each mesh is closed (watertight, outward normals) and in its part's frame (module docstring);
    a few hundred triangles each."""
    jaw_1 = _jaw_mesh(LND.jaw)
    jaw_2 = trimesh.Trimesh(
        vertices=jaw_1.vertices * np.array([1.0, -1.0, 1.0]), faces=jaw_1.faces[:, ::-1], process=False
    )
    yaw_a = PSM_LND_DH[5].a_m
    clevis = _cylinder(CLEVIS_RADIUS_M, 0.0, yaw_a, make_T(rot_y(np.pi / 2)))
    meshes = {
        "cannula": _cylinder(CANNULA_RADIUS_M, 0.0, CANNULA_LENGTH_M),
        "shaft": _cylinder(LND.shaft_diameter_m / 2, 0.0, LND.shaft_length_m),
        "wrist_pitch": _ball(LND.wrist_pitch_radius_m),
        "clevis": clevis,
        "wrist_yaw": _ball(LND.wrist_yaw_radius_m),
        "jaw_1": jaw_1,
        "jaw_2": _outward(jaw_2),
    }
    colours = {"cannula": CANNULA_RGB, "shaft": SHAFT_RGB, "jaw_1": JAW_RGB, "jaw_2": JAW_RGB}
    return tuple(ToolPart(name, meshes[name], colours.get(name, WRIST_RGB)) for name in PART_NAMES)


def _link_frames(q: np.ndarray, dh: tuple[DhJoint, ...]) -> list[np.ndarray]:
    """T_base_link (4, 4) of each DH link frame at joints q: [outer_yaw_link, ..., wrist_yaw_link]."""
    frames = []
    T = np.eye(4)
    for joint, value in zip(dh, q, strict=True):
        T = T @ dh_link_transform(joint, float(value))
        frames.append(T)
    return frames


def part_poses(
    q: np.ndarray, jaw_rad: float, kinematics: PsmKinematics | None = None
) -> dict[str, np.ndarray]:
    """T_base_part (4, 4) of every part (`PART_NAMES`) at joints q (6,) and jaw opening jaw_rad.

    q is the PSM joint vector (rad, insertion in m); jaw_rad the angle between the jaws (rad),
    each jaw turning by half of it. Negative openings (the dVRK squeezing a grasp) show closed
    jaws, since the jaws cannot pass through each other. The link frames come from the DH table
    of `kinematics` (default: the Large Needle Driver table); the jaws are hinged on the control
    point, the pose `PsmKinematics.forward` gives."""
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q must have shape (6,), got {q.shape}")
    dh = PSM_LND_DH if kinematics is None else kinematics.dh
    frames = _link_frames(q, dh)
    T_insertion, T_roll, T_pitch, T_yaw = frames[2], frames[3], frames[4], frames[5]
    # Turn z to point along the shaft toward the RCM (out of the patient).
    to_outward = make_T(rot_x(np.pi)) if shaft_sign(dh) < 0 else np.eye(4)
    T_cannula = make_T(T_insertion[:3, :3] @ to_outward[:3, :3])
    T_cp = T_yaw @ make_T(TOOLTIP_R)
    half = max(float(jaw_rad), 0.0) / 2
    return {
        "cannula": T_cannula,
        "shaft": T_roll @ to_outward,
        "wrist_pitch": T_pitch,
        "clevis": T_pitch.copy(),
        "wrist_yaw": T_yaw,
        "jaw_1": T_cp @ make_T(rot_x(half)),
        "jaw_2": T_cp @ make_T(rot_x(-half)),
    }


def _unit(v: np.ndarray, what: str) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-12:
        raise ValueError(f"{what} must be a finite non-zero (3,) vector, got {v!r}")
    return v / np.linalg.norm(v)


def needle_tube(
    center: np.ndarray,
    normal: np.ndarray,
    radius_m: float,
    wire_radius_m: float,
    start_dir: np.ndarray | None,
    arc_rad: float,
) -> trimesh.Trimesh:
    """Closed tube mesh (world coordinates, m) of wire radius `wire_radius_m` along a circle arc.

    The circle has centre `center` (3,), plane normal `normal` (3,) and radius `radius_m`. The arc
    starts at `start_dir` (3,; projected onto the plane) and turns by `arc_rad` about `normal`
    (right-handed; negative turns the other way), capped at both ends. With `start_dir` None the
    tube is the full circle (a torus) and `arc_rad` is not used. At most about 2k triangles."""
    c = np.asarray(center, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ValueError(f"center must be a finite (3,) vector, got {center!r}")
    n = _unit(normal, "normal")
    if not 0 < wire_radius_m < radius_m:
        raise ValueError(f"need 0 < wire_radius_m < radius_m, got {wire_radius_m} and {radius_m}")
    full = start_dir is None or abs(arc_rad) >= 2 * np.pi - 1e-9
    if start_dir is None:
        helper = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = np.cross(n, helper)
    else:
        if not np.isfinite(arc_rad) or arc_rad == 0:
            raise ValueError(f"arc_rad must be finite and non-zero, got {arc_rad}")
        s = _unit(start_dir, "start_dir")
        u = s - np.dot(s, n) * n
        if np.linalg.norm(u) < 1e-9:
            raise ValueError("start_dir must not be parallel to normal")
    u = u / np.linalg.norm(u)
    v = np.cross(n, u)
    sweep = 2 * np.pi if full else float(arc_rad)
    segments = max(4, math.ceil(NEEDLE_SEGMENTS * abs(sweep) / (2 * np.pi)))
    angles = np.linspace(0.0, sweep, segments + 1)
    if full:
        angles = angles[:-1]
    radial = np.cos(angles)[:, None] * u + np.sin(angles)[:, None] * v  # (rings, 3)
    centres = c + radius_m * radial
    phi = np.linspace(0.0, 2 * np.pi, NEEDLE_SIDES, endpoint=False)
    ring = np.cos(phi)[None, :, None] * radial[:, None, :] + np.sin(phi)[None, :, None] * n
    vertices = (centres[:, None, :] + wire_radius_m * ring).reshape(-1, 3)
    rings = len(angles)
    sides = NEEDLE_SIDES
    i, j = np.meshgrid(np.arange(segments), np.arange(sides), indexing="ij")
    a = (i * sides + j).ravel()
    b = (i * sides + (j + 1) % sides).ravel()
    c_next = (((i + 1) % rings) * sides + j).ravel()
    d_next = (((i + 1) % rings) * sides + (j + 1) % sides).ravel()
    faces = np.concatenate([np.stack([a, c_next, b], 1), np.stack([b, c_next, d_next], 1)])
    if not full:
        start, end = len(vertices), len(vertices) + 1
        vertices = np.vstack([vertices, centres[0], centres[-1]])
        k = np.arange(sides)
        last = segments * sides
        caps = [np.stack([np.full(sides, start), k, (k + 1) % sides], 1)]
        caps.append(np.stack([np.full(sides, end), last + (k + 1) % sides, last + k], 1))
        faces = np.concatenate([faces, *caps])
    return _outward(trimesh.Trimesh(vertices=vertices, faces=faces, process=False))
