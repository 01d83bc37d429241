"""The calibration plate in the simulator: the target's picture on a thin plate that an arm holds
in its jaws (`SimWorld.hold_plate`), drawn by pybullet; it moves with the jaws, touches nothing.

Its nominal grip (`NOMINAL_T_TOOL_TARGET`): the plate's face across the jaws' closing direction
(the control frame's y), its printed face toward +y (at the bench's home pose, toward the stereo
camera), centred on the jaw axis (x) and reaching from just past the jaws' tips along z."""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import numpy as np

from houston.core.calibration_target import CharucoTarget
from houston.core.records import write_atomically, write_png
from houston.core.transforms import make_T

__all__ = ["PLATE_MARGIN_M", "nominal_T_tool_target", "plate_mesh"]

# White border around the printed board (m) and how far past the jaws' tips the board starts.
PLATE_MARGIN_M = 0.003
PAST_TIPS_M = 0.004
# Target axes in the control frame: x_t = x (the jaw axis), y_t = z (along the jaws), z_t = -y.
_R_TOOL_TARGET = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def nominal_T_tool_target(target: CharucoTarget, thickness_m: float = 0.001) -> np.ndarray:
    """The target frame in the control frame (4, 4) as the plate is meant to be gripped."""
    width_m, _ = target.size_m
    return make_T(_R_TOOL_TARGET, np.array([-width_m / 2, thickness_m / 2, PAST_TIPS_M + PLATE_MARGIN_M]))


def plate_mesh(target: CharucoTarget, px_per_square: int = 64) -> tuple[Path, Path]:
    """An OBJ of the plate's printed face (a textured quad in the target frame, margin included,
    facing -z) and its texture (PNG), written once per target into the temporary folder."""
    key = hashlib.sha256(repr((target, px_per_square)).encode()).hexdigest()[:12]
    folder = Path(tempfile.gettempdir())
    obj, png = folder / f"houston-plate-{key}.obj", folder / f"houston-plate-{key}.png"
    if obj.exists() and png.exists():
        return obj, png
    margin_px = round(PLATE_MARGIN_M / target.square_m * px_per_square)
    picture = target.picture(px_per_square, margin_px)
    h_px, w_px = picture.shape
    to_target = target.picture_to_target(px_per_square, margin_px)
    # The quad's corners are the picture's outer pixel edges, in the target frame.
    corners_px = np.array(
        [[-0.5, -0.5, 1], [w_px - 0.5, -0.5, 1], [w_px - 0.5, h_px - 0.5, 1], [-0.5, h_px - 0.5, 1]]
    )
    xy = corners_px @ to_target.T
    uv = [(0.0, 1.0), (1.0, 1.0), (1.0, 0.0), (0.0, 0.0)]  # OBJ texture v runs up the picture
    lines = [f"v {x:.7f} {y:.7f} 0.0" for x, y, _ in xy] + [f"vt {u} {v}" for u, v in uv] + ["vn 0 0 -1"]
    lines += ["f 1/1/1 3/3/1 2/2/1", "f 1/1/1 4/4/1 3/3/1"]
    write_png(png, picture)
    write_atomically(obj, "\n".join(lines) + "\n")
    return obj, png
