"""The pybullet bodies of the simulated bench's scene that `houston.sim.world.SimWorld` builds: the
table (its top at z = 0 in the world frame, m) and its texture, the distractor objects on it, and
the needle's rigid body (capsules along its centreline for collisions, its mesh drawn), its frame
at the needle's centre of mass.

Each function takes the world's pybullet client `p` and returns the pybullet id it made.
"""

from __future__ import annotations

import hashlib
import itertools
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from houston.core.transforms import R_to_quat_xyzw, make_T, quat_xyzw_to_R
from houston.sim.needle import NeedleSpec
from houston.sim.pybullet_appearance import PybulletAppearance, table_texture
from houston.sim.pybullet_silence import c_output_silenced

with c_output_silenced():
    import pybullet

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

__all__ = [
    "NEEDLE_COLLISION_SEGMENTS",
    "TABLE_THICKNESS_M",
    "load_table_texture",
    "make_distractor",
    "make_needle_body",
    "make_table",
]

TABLE_THICKNESS_M = 0.01
NEEDLE_COLLISION_SEGMENTS = 12


def make_table(p: BulletClient, table_size_m: tuple[float, float]) -> int:
    """The table, `table_size_m` (x, y) (m) and TABLE_THICKNESS_M thick, its top at z = 0."""
    sx, sy = table_size_m
    half = [sx / 2, sy / 2, TABLE_THICKNESS_M / 2]
    col = p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    vis = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[1, 1, 1, 1])
    return p.createMultiBody(0, col, vis, [0, 0, -TABLE_THICKNESS_M / 2])


def load_table_texture(p: BulletClient, style: PybulletAppearance, key: int) -> int:
    """The table's texture in `style`, written to a PNG named by `key` (the world's hash of the
    style's texture settings) and loaded: its pybullet texture id."""
    path = Path(tempfile.gettempdir()) / f"houston-texture-{key & 0xFFFFFFFF:08x}.png"
    cv2.imwrite(str(path), cv2.cvtColor(table_texture(style), cv2.COLOR_RGB2BGR))
    return p.loadTexture(str(path))


def make_distractor(p: BulletClient, rng: np.random.Generator) -> int:
    """One distractor object (a box, cylinder or sphere of a few mm to 2 cm) on the table, its
    shape, colour and place drawn from `rng`; drawn only, touching nothing."""
    size = rng.uniform(0.004, 0.02)
    grey = rng.random() < 0.4
    rgba = [*([rng.uniform(0.4, 0.8)] * 3 if grey else rng.uniform(0, 1, 3)), 1.0]
    kind = rng.integers(3)
    if kind == 0:
        vis = p.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=[size, size * 0.6, size * 0.4], rgbaColor=rgba
        )
    elif kind == 1:
        vis = p.createVisualShape(
            pybullet.GEOM_CYLINDER, radius=size * 0.5, length=size * 1.5, rgbaColor=rgba
        )
    else:
        vis = p.createVisualShape(pybullet.GEOM_SPHERE, radius=size * 0.6, rgbaColor=rgba)
    radius, angle = rng.uniform(0.05, 0.15), rng.uniform(0, 2 * np.pi)
    pos = [radius * np.cos(angle), radius * np.sin(angle), size * 0.5]
    quat = R_to_quat_xyzw(make_T()[:3, :3] if kind == 2 else _random_rotation(rng)).tolist()
    return p.createMultiBody(0, -1, vis, pos, quat)


def make_needle_body(p: BulletClient, needle: NeedleSpec, com: np.ndarray) -> int:
    """The needle's rigid body: NEEDLE_COLLISION_SEGMENTS capsules along its centreline and its
    mesh, in a frame at `com` (3,) (m, needle frame), the body's centre of mass."""
    key = hashlib.sha256(repr(needle).encode()).hexdigest()[:12]
    obj = Path(tempfile.gettempdir()) / f"houston-needle-{key}.obj"
    if not obj.exists():
        tmp = obj.with_suffix(f".{os.getpid()}.tmp.obj")  # workers may export the same needle at once
        needle.mesh().export(str(tmp))
        tmp.replace(obj)
    ends = needle.centreline(NEEDLE_COLLISION_SEGMENTS + 1)
    positions, orientations, lengths = [], [], []
    for a, b in itertools.pairwise(ends):
        d = b - a
        z = d / np.linalg.norm(d)
        x = np.cross(z, [0.0, 0.0, 1.0])
        R = np.column_stack([x / np.linalg.norm(x), np.cross(z, x / np.linalg.norm(x)), z])
        positions.append(((a + b) / 2 - com).tolist())
        orientations.append(R_to_quat_xyzw(R).tolist())
        lengths.append(float(np.linalg.norm(d)))
    r = needle.wire_diameter_m / 2
    col = p.createCollisionShapeArray(
        [pybullet.GEOM_CAPSULE] * len(lengths),
        radii=[r] * len(lengths),
        lengths=lengths,
        collisionFramePositions=positions,
        collisionFrameOrientations=orientations,
    )
    appearance = needle.appearance
    vis = p.createVisualShape(
        pybullet.GEOM_MESH,
        fileName=str(obj),
        rgbaColor=list(appearance.rgba),
        specularColor=[appearance.specular] * 3,
        visualFramePosition=(-com).tolist(),
    )
    uid = p.createMultiBody(needle.mass_kg, col, vis, [0, 0, 0.5])
    p.changeDynamics(uid, -1, lateralFriction=0.6, restitution=0.05)
    return uid


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return quat_xyzw_to_R(q / np.linalg.norm(q))
