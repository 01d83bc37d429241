"""The calibration plate in the simulator: the target's picture on a thin plate that an arm holds
in its jaws (`SimWorld.hold_plate`), drawn by both renderers; it moves with the jaws, touches
nothing. Its nominal grip is `core.calibration_target.nominal_T_tool_target`."""

from __future__ import annotations

import hashlib
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from houston.core.calibration_target import PLATE_MARGIN_M, CharucoTarget
from houston.core.records import write_atomically, write_png

__all__ = ["PX_PER_SQUARE", "HeldPlate", "plate_mesh", "plate_picture"]


@dataclass(frozen=True)
class HeldPlate:
    """The plate an arm holds: the arm, the target printed on it, and the target frame in the
    arm's control frame (4, 4), truly (the jaws' true pose). Small and picklable: it travels in
    a scene snapshot to render workers."""

    arm: str
    target: CharucoTarget
    T_tool_target: np.ndarray

    @property
    def key(self) -> tuple[str, CharucoTarget, bytes]:
        """What tells this plate in this grip from another (hashable)."""
        return self.arm, self.target, np.asarray(self.T_tool_target, float).tobytes()

    def same(self, other: HeldPlate | None) -> bool:
        """Whether `other` is this plate in the same grip."""
        return other is not None and other.key == self.key

    def outline_target_m(self) -> tuple[np.ndarray, np.ndarray]:
        """The plate's printed face in the target frame: its low and high (x, y) corners (2,) each
        (m), margin included; the plate reaches `PLATE_THICKNESS_M` behind it along +z."""
        width_m, height_m = self.target.size_m
        low = np.full(2, -PLATE_MARGIN_M)
        return low, np.array([width_m, height_m]) + PLATE_MARGIN_M


# Pixels per square of the plate's picture, in both renderers.
PX_PER_SQUARE = 64


def plate_picture(target: CharucoTarget, px_per_square: int = PX_PER_SQUARE) -> tuple[np.ndarray, np.ndarray]:
    """The plate's printed face as a picture (H, W) uint8, its margin included, and the affine map
    (3, 3) from its pixels (u, v, 1) to target points (x, y, 1), m."""
    margin_px = round(PLATE_MARGIN_M / target.square_m * px_per_square)
    return target.picture(px_per_square, margin_px), target.picture_to_target(px_per_square, margin_px)


def plate_mesh(target: CharucoTarget, px_per_square: int = PX_PER_SQUARE) -> tuple[Path, Path]:
    """An OBJ of the plate's printed face (a textured quad in the target frame, margin included,
    facing -z) and its texture (PNG), written once per target into the temporary folder."""
    key = hashlib.sha256(repr((target, px_per_square)).encode()).hexdigest()[:12]
    folder = Path(tempfile.gettempdir())
    obj, png = folder / f"houston-plate-{key}.obj", folder / f"houston-plate-{key}.png"
    if obj.exists() and png.exists():
        return obj, png
    picture, to_target = plate_picture(target, px_per_square)
    h_px, w_px = picture.shape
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
