"""The stereo snapshot folder: what `houston snapshot --stereo` writes and `houston estimate --dir`
reads. One rectified pair, `left.png` and `right.png`; their ROS camera_info YAMLs, `left.yaml`
and `right.yaml`; and `gripper.json` (optional):

    {"frame_id": "stereo_left_optical", "arm": "PSM1",
     "gripper_m": [x, y, z],    # the holding arm's control point (its measured_cp, the dVRK's
                                # tool tip) as the encoders report it, left optical frame, m
     "radius_m": 0.0125,        # the needle's nominal radius (its catalogue size), m
     "truth": {"note": ..., "center_m": [...], "normal": [...], "tip_m": [...], "radius_m": ...}}

`truth` is the simulator's ground truth of the needle in the left optical frame: it scores an
estimate and is never an estimator's input; so are `truth_left_mask.png` and
`truth_right_mask.png` beside a simulated pair (the renderer's needle masks, 0 or 255), a
scripted labeller's eyes. Every key but `gripper_m`, `radius_m` and `truth`
is for people; each of the three may be absent (`houston estimate --dir` then has no tip hint,
takes `--radius`, reports no errors).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.perception.calibration_yaml import write_camera_info

__all__ = [
    "DECIMALS",
    "GRIPPER_FILE",
    "LEFT_IMAGE",
    "LEFT_INFO",
    "PAIR_FILES",
    "RIGHT_IMAGE",
    "RIGHT_INFO",
    "SNAPSHOT_FOLDER",
    "TRUTH_MASK_FILES",
    "TRUTH_NOTE",
    "GripperFile",
    "NeedleTruth",
    "is_pair_folder",
    "next_snapshot_folder",
    "pair_folders",
    "read_gripper_file",
    "write_pair_folder",
]

LEFT_IMAGE = "left.png"
RIGHT_IMAGE = "right.png"
LEFT_INFO = "left.yaml"
RIGHT_INFO = "right.yaml"
GRIPPER_FILE = "gripper.json"
TRUTH_MASK_FILES = ("truth_left_mask.png", "truth_right_mask.png")  # simulated pairs only
# The files that make a folder a snapshot (gripper.json is optional).
PAIR_FILES = (LEFT_IMAGE, RIGHT_IMAGE, LEFT_INFO, RIGHT_INFO)
TRUTH_NOTE = "ground truth from the simulator, for scoring only (never an estimator's input)"
# Digits kept of each coordinate (m): a micrometre is far below what any estimate resolves.
DECIMALS = 7


@dataclass(frozen=True)
class NeedleTruth:
    """The true needle in the left optical frame: centre (3,) (m), unit normal (3,) (the needle
    frame's z), sharp tip (3,) (m, arc angle 0) and radius (m)."""

    center_m: np.ndarray
    normal: np.ndarray
    tip_m: np.ndarray
    radius_m: float

    @staticmethod
    def from_pose(T_left_needle: np.ndarray, radius_m: float) -> NeedleTruth:
        """The truth of a needle frame's pose (4, 4) in the left optical frame."""
        tip = T_left_needle[:3, :3] @ np.array([radius_m, 0.0, 0.0]) + T_left_needle[:3, 3]
        return NeedleTruth(T_left_needle[:3, 3].copy(), T_left_needle[:3, 2].copy(), tip, float(radius_m))

    def T_left_needle(self) -> np.ndarray:
        """The needle frame's pose (4, 4): origin the centre, z the normal, x toward the tip."""
        z = self.normal / np.linalg.norm(self.normal)
        x = self.tip_m - self.center_m
        x = x - (x @ z) * z
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = self.center_m
        return T

    def to_json(self) -> dict[str, Any]:
        """The `truth` object of gripper.json."""
        return {
            "note": TRUTH_NOTE,
            "center_m": _vector(self.center_m),
            "normal": _vector(self.normal),
            "tip_m": _vector(self.tip_m),
            "radius_m": round(self.radius_m, DECIMALS),
        }


@dataclass(frozen=True)
class GripperFile:
    """gripper.json: the holding arm and its encoder position (3,) in the left optical frame (m),
    the needle's nominal radius (m) and, from the simulator, the needle's truth; None: absent."""

    gripper_m: np.ndarray | None
    radius_m: float | None
    arm: str = ""
    frame_id: str = ""
    truth: NeedleTruth | None = None

    def to_json(self) -> dict[str, Any]:
        """The file's object."""
        out: dict[str, Any] = {"frame_id": self.frame_id, "arm": self.arm}
        if self.gripper_m is not None:
            out["gripper_m"] = _vector(self.gripper_m)
        if self.radius_m is not None:
            out["radius_m"] = round(self.radius_m, DECIMALS)
        if self.truth is not None:
            out["truth"] = self.truth.to_json()
        return out


def _vector(v: np.ndarray) -> list[float]:
    return [round(float(x), DECIMALS) for x in v]


def _point(data: dict[str, Any], key: str, path: Path) -> np.ndarray:
    try:
        values = np.asarray(data[key], dtype=float)
    except (TypeError, ValueError):
        raise HoustonError(f"{path}: {key} must be three numbers [x, y, z] in metres") from None
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise HoustonError(f"{path}: {key} must be three finite numbers [x, y, z] in metres")
    return values


def _radius(data: dict[str, Any], key: str, path: Path) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value) or value <= 0:
        raise HoustonError(f"{path}: {key} must be a positive number of metres, got {value!r}")
    return float(value)


def read_gripper_file(path: Path) -> GripperFile:
    """gripper.json at `path`; HoustonError naming the file and the field on damage."""
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise HoustonError(f"cannot read {path}: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise HoustonError(f"{path}: not a JSON file") from None
    if not isinstance(data, dict):
        raise HoustonError(f"{path}: expected a JSON object")
    truth = None
    if "truth" in data:
        raw = data["truth"]
        if not isinstance(raw, dict) or not {"center_m", "normal", "tip_m", "radius_m"} <= raw.keys():
            raise HoustonError(f"{path}: truth must hold center_m, normal, tip_m and radius_m")
        normal = _point(raw, "normal", path)
        if not np.isclose(np.linalg.norm(normal), 1.0, atol=1e-3):
            raise HoustonError(f"{path}: truth.normal must be a unit vector")
        truth = NeedleTruth(
            _point(raw, "center_m", path), normal, _point(raw, "tip_m", path), _radius(raw, "radius_m", path)
        )
    return GripperFile(
        _point(data, "gripper_m", path) if "gripper_m" in data else None,
        _radius(data, "radius_m", path) if "radius_m" in data else None,
        str(data.get("arm", "")),
        str(data.get("frame_id", "")),
        truth,
    )


def write_pair_folder(
    folder: Path,
    rgb_left: np.ndarray,
    rgb_right: np.ndarray,
    info_left: CameraInfo,
    info_right: CameraInfo,
    gripper: GripperFile,
    truth_masks: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[Path, ...]:
    """Write a snapshot into `folder` (made if new): the RGB images (H, W, 3) uint8, their
    calibrations, gripper.json and, from a simulator, the true needle masks (H, W) bool; the
    paths written. HoustonError if a file cannot be written."""
    written = []
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for name, rgb in ((LEFT_IMAGE, rgb_left), (RIGHT_IMAGE, rgb_right)):
            if not cv2.imwrite(str(folder / name), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
                raise HoustonError(f"cannot write image {folder / name}")
        for name, mask in zip(TRUTH_MASK_FILES, truth_masks or (), strict=False):
            if not cv2.imwrite(str(folder / name), mask.astype(np.uint8) * 255):
                raise HoustonError(f"cannot write image {folder / name}")
            written.append(folder / name)
        write_camera_info(info_left, folder / LEFT_INFO)
        write_camera_info(info_right, folder / RIGHT_INFO)
        (folder / GRIPPER_FILE).write_text(json.dumps(gripper.to_json(), indent=2) + "\n")
    except OSError as exc:
        raise HoustonError(f"cannot write the snapshot into {folder}: {exc.strerror or exc}") from None
    return (*(folder / name for name in (*PAIR_FILES, GRIPPER_FILE)), *written)


SNAPSHOT_FOLDER = "pair_{:04d}"  # the k-th snapshot of a series in one folder


def next_snapshot_folder(root: Path) -> Path:
    """The first `SNAPSHOT_FOLDER` under `root` that holds no snapshot yet."""
    k = 0
    while is_pair_folder(Path(root) / SNAPSHOT_FOLDER.format(k)):
        k += 1
    return Path(root) / SNAPSHOT_FOLDER.format(k)


def is_pair_folder(folder: Path) -> bool:
    """Whether `folder` holds any of a snapshot's files (one missing is the pair's problem)."""
    return any((folder / name).exists() for name in PAIR_FILES)


def pair_folders(root: Path, option: str = "dir") -> list[Path]:
    """The snapshots under `root`: `root` itself where it holds one, else its subfolders that
    do, in sorted order; HoustonError where there is none."""
    if not root.is_dir():
        raise HoustonError(f"--dir {root} {'is a file, not a folder' if root.exists() else 'does not exist'}")
    if is_pair_folder(root):
        return [root]
    try:
        folders = sorted(p for p in root.iterdir() if p.is_dir() and is_pair_folder(p))
    except OSError as exc:
        raise HoustonError(f"--{option} {root}: cannot list it ({exc.strerror or exc})") from None
    if not folders:
        raise HoustonError(
            f"--{option} {root} holds no stereo snapshot ({', '.join(PAIR_FILES)}), nor do its subfolders"
        )
    return folders
