"""Rays through pixels and what shading needs where they hit, shared by the still layer and the
per-frame drawing of the ray caster."""

from __future__ import annotations

import numpy as np

from houston.sim.pinhole import CameraModel
from houston.sim.raycast.geometry import normals_at
from houston.sim.raycast.scene import RaycastScene
from houston.sim.raycast.shading import SurfacePoints

__all__ = ["MaterialArrays", "pixel_rays", "surface_points"]

# rgb (S, 3), metallic, roughness, f0 (S,) of a scene's S shapes.
MaterialArrays = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def pixel_rays(model: CameraModel, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World unit directions (N, 3) of the rays through image points (u, v) (N,) (px, ROS
    convention: pixel (u, v) centred at u, v), and each direction's z in the camera frame (N,)."""
    cam = np.stack([(u - model.cx) / model.fx, (v - model.cy) / model.fy, np.ones_like(u)], axis=1)
    cam /= np.linalg.norm(cam, axis=1, keepdims=True)
    return cam @ model.T_world_camera[:3, :3].T, cam[:, 2]


def surface_points(
    scene: RaycastScene,
    materials: MaterialArrays,
    origin: np.ndarray,
    dirs: np.ndarray,
    t: np.ndarray,
    index: np.ndarray,
) -> SurfacePoints:
    """Shading inputs at the hits (every `index` >= 0) of rays from `origin` along `dirs` (N, 3),
    `t` (N,) (m) along them; the drape's texture colours and folds the table, the plate's
    picture colours the plate."""
    points = origin + t[:, None] * dirs
    normals = normals_at(scene.shapes, index, points).astype(np.float32)
    rgb, metallic, roughness, f0 = (a[index] for a in materials)
    table = index == scene.table_index
    if table.any():
        rgb[table] = scene.drape.albedo_at(points[table, :2])
        normals[table] = scene.drape.normal_at(points[table, :2])
    if scene.plate is not None:
        on_plate = index == scene.plate_index
        if on_plate.any():
            rgb[on_plate] = scene.plate.albedo_at(points[on_plate])
    to_eye = (-dirs).astype(np.float32)
    normals[np.einsum("ij,ij->i", normals, to_eye) < 0] *= -1
    return SurfacePoints(points.astype(np.float32), normals, to_eye, rgb, metallic, roughness, f0)
