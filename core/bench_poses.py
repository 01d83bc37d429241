"""A bench file with new poses: the arms' bases and the cameras' poses replaced in its text, the
rest (comments, sizes, intrinsics, home joints) carried over as written, and the dVRK's own
`base_frame` block for the same registration."""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import R_to_rpy

__all__ = ["camera_pose_fields", "dvrk_base_frame", "with_poses"]

_SECTION = re.compile(r"^\s*\[(?P<name>[^\]]+)\]\s*(#.*)?$")
_KEY = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_]+)\s*=")
# How far along its view axis a written camera's look_at point lies, m (any distance gives the
# same pose).
LOOK_AT_DISTANCE_M = 0.2


def _vector(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{float(v):.9g}" for v in values) + "]"


def camera_pose_fields(T_world_camera: np.ndarray) -> dict[str, np.ndarray]:
    """`position_m`, `look_at_m` and `up` giving the optical-frame pose (4, 4) exactly
    (`core.transforms.look_at_R`: z toward look_at, x = z x up)."""
    eye, R = T_world_camera[:3, 3], T_world_camera[:3, :3]
    return {"position_m": eye, "look_at_m": eye + LOOK_AT_DISTANCE_M * R[:, 2], "up": -R[:, 1]}


def with_poses(
    text: str,
    arms: Mapping[str, np.ndarray],
    cameras: Mapping[str, np.ndarray],
) -> str:
    """`text` (a bench TOML) with `[arms.NAME]`'s base_position_m and base_rpy_rad from
    `arms[NAME]` (T_world_base, 4 x 4) and `[cameras.NAME]`'s position_m, look_at_m and up from
    `cameras[NAME]` (T_world_camera); ConfigError if a section or key to replace is missing."""
    wanted: dict[str, dict[str, str]] = {}
    for name, T in arms.items():
        wanted[f"arms.{name}"] = {
            "base_position_m": _vector(T[:3, 3]),
            "base_rpy_rad": _vector(R_to_rpy(T[:3, :3])),
        }
    for name, T in cameras.items():
        wanted[f"cameras.{name}"] = {k: _vector(v) for k, v in camera_pose_fields(T).items()}
    out, section, done = [], "", set()
    for line in text.splitlines(keepends=True):
        if m := _SECTION.match(line):
            section = m["name"].strip()
        elif (m := _KEY.match(line)) and m["key"] in wanted.get(section, {}):
            ending = "\n" if line.endswith("\n") else ""
            line = f"{m['indent']}{m['key']} = {wanted[section][m['key']]}{ending}"
            done.add((section, m["key"]))
        out.append(line)
    missing = [f"{s}.{k}" for s, keys in wanted.items() for k in keys if (s, k) not in done]
    if missing:
        raise ConfigError(f"bench file: no {', '.join(missing)} to replace")
    return "".join(out)


def dvrk_base_frame(T_camera_base: np.ndarray, reference_frame: str = "camera") -> dict[str, object]:
    """The dVRK console's `base_frame` block (its system JSON) for an arm whose base sits at
    `T_camera_base` (4 x 4, m) in the camera's frame."""
    return {
        "base_frame": {"reference_frame": reference_frame, "transform": np.round(T_camera_base, 9).tolist()}
    }
