"""Ego-centric crops for the grasp policies, around the grasping jaw's kinematic projection.

π_x looks at the inclined (left stereo) camera, π_y at the overhead camera. Each crop is a
window of the full-resolution camera centred on where the encoders say the receiver's jaws
are, so the policy sees the gripper and the wire relative to each other, not the scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.interfaces import Arm, Camera, Roi
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T

__all__ = ["AXES", "CROPS", "CropSpec", "crop_roi", "ego_crop", "jaw_point"]

AXES = ("x", "y")


@dataclass(frozen=True)
class CropSpec:
    """Which camera (`stereo_left` or `overhead`) and the crop size (px) for one axis."""

    camera: str
    height: int
    width: int


# The crops extend along the axis they judge: world x is horizontal in the inclined camera,
# world y vertical in the overhead one.
CROPS: dict[str, CropSpec] = {"x": CropSpec("stereo_left", 140, 200), "y": CropSpec("overhead", 200, 70)}


def jaw_point(arm: Arm) -> np.ndarray:
    """Where the encoders put the middle of the jaws (world, m)."""
    return LND_JAW.grip_point(arm.measured_cp())


def crop_roi(camera: Camera, point_world: np.ndarray, spec: CropSpec) -> Roi:
    """Window of `camera` of the spec's size centred on a world point, clipped to the image."""
    info = camera.info
    p = inv_T(camera.T_world_camera) @ np.append(point_world, 1.0)
    u, v = info.project(p[:3])[0]
    u0 = int(np.clip(round(u - spec.width / 2), 0, info.width - spec.width))
    v0 = int(np.clip(round(v - spec.height / 2), 0, info.height - spec.height))
    return Roi(u0, v0, spec.width, spec.height)


def ego_crop(camera: Camera, arm: Arm, spec: CropSpec) -> np.ndarray:
    """The (H, W, 3) uint8 crop around the arm's jaws."""
    return camera.read(crop_roi(camera, jaw_point(arm), spec)).rgb
