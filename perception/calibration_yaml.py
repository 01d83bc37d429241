"""Read and write ROS `camera_info` YAML (what `camera_calibration` and camera drivers write)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from ruamel.yaml import YAML, YAMLError

from houston.core.errors import CalibrationError
from houston.core.interfaces import CameraInfo

__all__ = ["PLUMB_BOB_COEFFICIENTS", "read_camera_info", "write_camera_info"]


def _matrix(data: dict, key: str, shape: tuple[int, ...], path: Path) -> np.ndarray:
    try:
        values = np.asarray(data[key]["data"], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise CalibrationError(f"{path}: missing or non-numeric {key}.data") from None
    if values.size != int(np.prod(shape)) or not np.all(np.isfinite(values)):
        raise CalibrationError(f"{path}: {key} must hold {int(np.prod(shape))} finite numbers")
    return values.reshape(shape)


# plumb_bob's k1 k2 t1 t2 k3: the coefficients a calibration without distortion_coefficients has.
PLUMB_BOB_COEFFICIENTS = 5


def _distortion(data: dict, path: Path) -> np.ndarray:
    """distortion_coefficients.data as a flat array (none given: plumb_bob's, all zero)."""
    entry = data.get("distortion_coefficients", {})
    try:
        values = np.asarray(entry.get("data", [0.0] * PLUMB_BOB_COEFFICIENTS), dtype=float).ravel()
    except (AttributeError, TypeError, ValueError):
        raise CalibrationError(f"{path}: non-numeric distortion_coefficients.data") from None
    if not np.all(np.isfinite(values)):
        raise CalibrationError(f"{path}: distortion_coefficients must be finite numbers")
    return values


def read_camera_info(path: Path | str) -> CameraInfo:
    """CameraInfo of a ROS calibration YAML; CalibrationError naming the file and field."""
    path = Path(path)
    try:
        data = YAML(typ="safe").load(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise CalibrationError(f"cannot read calibration {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise CalibrationError(f"{path}: not a camera_info YAML (not text; an image?)") from None
    except YAMLError as exc:
        raise CalibrationError(f"{path}: not valid YAML ({exc.__class__.__name__})") from None
    if not isinstance(data, dict):
        raise CalibrationError(f"{path}: expected a camera_info mapping")
    try:
        width, height = int(data["image_width"]), int(data["image_height"])
    except (KeyError, TypeError, ValueError):
        raise CalibrationError(f"{path}: missing image_width / image_height") from None
    K = _matrix(data, "camera_matrix", (3, 3), path)
    P = _matrix(data, "projection_matrix", (3, 4), path)
    D = _distortion(data, path)
    R = _matrix(data, "rectification_matrix", (3, 3), path) if "rectification_matrix" in data else np.eye(3)
    if P[0, 0] <= 0 or P[1, 1] <= 0:
        raise CalibrationError(f"{path}: projection_matrix has no positive focal length")
    return CameraInfo(
        width,
        height,
        K,
        P,
        str(data.get("camera_name", path.stem)),
        D,
        R,
        str(data.get("distortion_model", "plumb_bob")),
    )


def write_camera_info(info: CameraInfo, path: Path | str) -> None:
    """Write a CameraInfo as ROS calibration YAML."""
    stream = io.StringIO()
    yaml = YAML(typ="safe")
    yaml.default_flow_style = None
    yaml.dump(info.to_ros_dict(), stream)
    Path(path).write_text(stream.getvalue())
