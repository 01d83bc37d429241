"""The calibration target an arm carries for the arm-to-camera registration (`houston
calibrate`): a ChArUco plate (`cv2.aruco`), its corners in its own frame and its picture (what a
printer, or the simulator, puts on the plate); perception finds it (`perception.calib_target`).

The target frame (OpenCV's): origin at the board's outer corner, x along its `squares_x`
squares, y along its `squares_y` (down the picture), z into the plate: the printed face looks
along -z; metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import make_T

__all__ = ["PLATE_MARGIN_M", "PLATE_THICKNESS_M", "CharucoTarget", "nominal_T_tool_target"]

# Squares each way at most (a 10 x 10 board holds 50 markers, DICT_4X4_50's all), and the largest
# marker in its square that leaves a white border cv2.aruco can find around it.
MAX_SQUARES = 10
MAX_MARKER_FRACTION = 0.8
# White border around the printed board (m) and how far past the jaws' tips the board starts.
PLATE_MARGIN_M = 0.003
PAST_TIPS_M = 0.004
PLATE_THICKNESS_M = 0.001
# Target axes in the control frame: x_t = x (the jaw axis), y_t = z (along the jaws), z_t = -y.
_R_TOOL_TARGET = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class CharucoTarget:
    """A ChArUco board: squares along x and y, the square's and the marker's side (m), the
    ArUco dictionary (a `cv2.aruco.DICT_*` name)."""

    # 8 mm squares: at the stereo camera's 0.2-0.3 m a square is 19-28 px and a marker's cell
    # 2.4 px or more, found to 35 deg of tilt by pybullet's cameras; 6 mm squares were found only
    # face-on. Lab A's blurred camera needs 12 mm (docs/calibration.md).
    squares_x: int = 5
    """squares along the board's x, 3..10"""
    squares_y: int = 4
    """squares along the board's y, 3..10"""
    square_m: float = 0.008
    """side of a square, m in 0.002..0.05"""
    marker_m: float = 0.006
    """side of a marker inside a white square, m in (0, 0.8 x square-m]"""
    dictionary: str = "DICT_4X4_50"
    """the ArUco dictionary, a cv2.aruco DICT_* name"""

    def __post_init__(self) -> None:
        if not (3 <= self.squares_x <= MAX_SQUARES and 3 <= self.squares_y <= MAX_SQUARES):
            raise ConfigError(
                f"target: 3 to {MAX_SQUARES} squares each way, got {self.squares_x} x {self.squares_y}"
            )
        if not 0.002 <= self.square_m <= 0.05:
            raise ConfigError(f"target: the square's side must be within 0.002..0.05 m, got {self.square_m}")
        if not 0 < self.marker_m <= MAX_MARKER_FRACTION * self.square_m:
            raise ConfigError(
                f"target: the marker ({self.marker_m} m) must be positive and at most "
                f"{MAX_MARKER_FRACTION} of the square"
            )
        if not (self.dictionary.startswith("DICT_") and hasattr(cv2.aruco, self.dictionary)):
            raise ConfigError(f"target: unknown ArUco dictionary {self.dictionary!r}")

    @cached_property
    def board(self) -> Any:
        """The `cv2.aruco.CharucoBoard`."""
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard((self.squares_x, self.squares_y), self.square_m, self.marker_m, d)

    @property
    def size_m(self) -> tuple[float, float]:
        """The printed board's width and height (m), margins not counted."""
        return self.squares_x * self.square_m, self.squares_y * self.square_m

    @cached_property
    def corners_target_m(self) -> np.ndarray:
        """The inner chessboard corners (N, 3) in the target frame, m, by corner id."""
        return np.asarray(self.board.getChessboardCorners(), float).reshape(-1, 3)

    def picture(self, px_per_square: int = 64, margin_px: int = 32) -> np.ndarray:
        """The board as printed (H, W) uint8, `margin_px` of white around it (`picture_to_target`
        maps its pixels to the target frame)."""
        size = (
            self.squares_x * px_per_square + 2 * margin_px,
            self.squares_y * px_per_square + 2 * margin_px,
        )
        return np.asarray(self.board.generateImage(size, marginSize=margin_px, borderBits=1))

    def picture_to_target(self, px_per_square: int = 64, margin_px: int = 32) -> np.ndarray:
        """The affine map (3, 3) from `picture`'s pixels (u, v, 1) to target points (x, y, 1), m."""
        s = self.square_m / px_per_square
        return np.array([[s, 0.0, (0.5 - margin_px) * s], [0.0, s, (0.5 - margin_px) * s], [0.0, 0.0, 1.0]])


def nominal_T_tool_target(target: CharucoTarget, thickness_m: float = PLATE_THICKNESS_M) -> np.ndarray:
    """The target frame in the control frame (4, 4) as the plate is meant to be gripped: its face
    across the jaws' closing direction (the control frame's y), the printed face toward +y (at the
    bench's home pose, toward the stereo camera), centred on the jaw axis (x) and reaching from
    just past the jaws' tips along z."""
    width_m, _ = target.size_m
    return make_T(_R_TOOL_TARGET, np.array([-width_m / 2, thickness_m / 2, PAST_TIPS_M + PLATE_MARGIN_M]))
