"""The calibration target an arm carries for the arm-to-camera registration: a ChArUco plate
(`cv2.aruco`), its corners in its own frame, its picture (what a printer, or the simulator,
puts on the plate) and where a rectified stereo pair sees its corners.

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
from houston.core.interfaces import CameraInfo
from houston.perception.triangulate import triangulate

__all__ = ["CharucoTarget", "TargetView"]


@dataclass(frozen=True)
class TargetView:
    """Where a view found the target's corners: their ids (M,) and pixels (M, 2), or (for a
    stereo pair) their points in the left optical frame (M, 3), m."""

    corner_ids: np.ndarray
    points: np.ndarray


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

    def detect(self, image: np.ndarray) -> TargetView:
        """The corners one image (H, W, 3) RGB or (H, W) grey shows: ids (M,) and sub-pixel
        pixels (M, 2); none found: empty arrays."""
        grey = image if image.ndim == 2 else cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2GRAY)
        corners, ids, _, _ = cv2.aruco.CharucoDetector(self.board).detectBoard(grey)
        if ids is None or corners is None:
            return TargetView(np.zeros(0, np.int64), np.zeros((0, 2)))
        return TargetView(ids.ravel().astype(np.int64), corners.reshape(-1, 2).astype(float))

    def stereo_points(
        self, left: np.ndarray, right: np.ndarray, left_info: CameraInfo, right_info: CameraInfo
    ) -> TargetView:
        """The corners both images of a rectified pair show, triangulated: ids (M,) and points
        (M, 3) in the left optical frame, m; a corner whose rows differ by more than a pixel in
        the two images (a false match) is left out."""
        a, b = self.detect(left), self.detect(right)
        common, ia, ib = np.intersect1d(a.corner_ids, b.corner_ids, return_indices=True)
        uv_left, uv_right = a.points[ia], b.points[ib]
        same_row = np.abs(uv_left[:, 1] - uv_right[:, 1]) <= 1.0
        points = triangulate(uv_left[same_row], uv_right[same_row], left_info, right_info)
        return TargetView(common[same_row], points)
