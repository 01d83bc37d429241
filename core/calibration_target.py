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

__all__ = ["CharucoTarget"]


@dataclass(frozen=True)
class CharucoTarget:
    """A ChArUco board: squares along x and y, the square's and the marker's side (m), the
    ArUco dictionary (a `cv2.aruco.DICT_*` name)."""

    squares_x: int = 5
    squares_y: int = 4
    # 8 mm squares: at the stereo camera's 0.2-0.3 m a square is 19-28 px and a marker's cell
    # 2.4 px or more, found to 35 deg of tilt; 6 mm squares were found only face-on.
    square_m: float = 0.008
    marker_m: float = 0.006
    dictionary: str = "DICT_4X4_50"

    def __post_init__(self) -> None:
        if self.squares_x < 3 or self.squares_y < 3:
            raise ConfigError(f"target: at least 3 x 3 squares, got {self.squares_x} x {self.squares_y}")
        if not 0 < self.marker_m < self.square_m:
            raise ConfigError(f"target: the marker ({self.marker_m} m) must be smaller than the square")
        if not hasattr(cv2.aruco, self.dictionary):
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
