"""Coarse-to-fine needle segmentation of large images: the network on the image downscaled by
`factor`, then at full resolution only in boxes around the needle candidates the coarse pass
found; zero elsewhere.

The coarse pass at factor 2 costs a quarter of the full pass and the boxes around a needle a few
percent of the frame. Inside a box, at least `margin_px` from its edge, the result is the plain
segmenter's: boxes start on the networks' cell grid (multiples of `SIDE_MULTIPLE`) and the default
margin exceeds the full-resolution pass's receptive-field radius (the U-Net's ~30 px). The coarse
pass may run another network, the cheap patch detector (`DETECTOR_CONFIG`): its map only places
the boxes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.perception.mask_cleanup import CONNECTIVITY
from houston.perception.segnet import DETECTOR_WEIGHTS, SIDE_MULTIPLE, Segmenter, shipped_segmenter

__all__ = [
    "DETECTOR_CONFIG",
    "FULL_FRAME_MIN_PIXELS",
    "MAX_BOXES",
    "MAX_FACTOR",
    "MAX_MARGIN_PX",
    "Box",
    "CoarseFineConfig",
    "CoarseFineSegmenter",
    "candidate_boxes",
    "detected_segmenter",
    "full_frame_segmenter",
]

MAX_FACTOR = 8
MAX_MARGIN_PX = 256
MAX_BOXES = 64
# Images below a quarter of a 1280x720 frame go straight to the full-resolution network: on
# 256x192 windows (49 k pixels) the coarse pass at factor 2 misses the needle in some (mask IoU
# with the full-resolution pass 0.91 on average over 16 rendered window pairs, down to 0.03).
FULL_FRAME_MIN_PIXELS = 640 * 360


@dataclass(frozen=True)
class CoarseFineConfig:
    """`factor` (1..8): the coarse pass's downscaling (1: none); `candidate_threshold` (0..1, below the
    segmenter's threshold): coarse probability that makes a pixel a needle candidate;
    `margin_px` (0..256, full-resolution pixels) around the candidates, boxes closer than twice
    that merged; at most `max_boxes` (1..64) boxes, the most probable first, together at most
    `max_area_fraction` (0..1] of the image (the first box is always kept); images of fewer
    than `min_pixels` (>= 0) pixels are segmented whole at full resolution, or, with
    `small_factor` (0..8; 0: whole) set, coarse-to-fine at that factor; candidate regions of
    fewer than `min_candidate_px` (>= 1) full-resolution pixels are speckle and get no box."""

    factor: int = 2
    candidate_threshold: float = 0.1
    margin_px: int = 32
    max_boxes: int = 8
    max_area_fraction: float = 0.25
    min_pixels: int = FULL_FRAME_MIN_PIXELS
    min_candidate_px: int = 1
    small_factor: int = 0

    def __post_init__(self) -> None:
        if not 0 <= self.small_factor <= MAX_FACTOR:
            raise ConfigError(f"small_factor must be within 0..{MAX_FACTOR}, got {self.small_factor}")
        if self.min_candidate_px < 1:
            raise ConfigError(f"min_candidate_px must be >= 1, got {self.min_candidate_px}")
        if not 1 <= self.factor <= MAX_FACTOR:
            raise ConfigError(f"factor must be within 1..{MAX_FACTOR}, got {self.factor}")
        if not 0.0 < self.candidate_threshold < 1.0:
            raise ConfigError(f"candidate_threshold must be within (0, 1), got {self.candidate_threshold}")
        if not 0 <= self.margin_px <= MAX_MARGIN_PX:
            raise ConfigError(f"margin_px must be within 0..{MAX_MARGIN_PX}, got {self.margin_px}")
        if not 1 <= self.max_boxes <= MAX_BOXES:
            raise ConfigError(f"max_boxes must be within 1..{MAX_BOXES}, got {self.max_boxes}")
        if not 0.0 < self.max_area_fraction <= 1.0:
            raise ConfigError(f"max_area_fraction must be within (0, 1], got {self.max_area_fraction}")
        if self.min_pixels < 0:
            raise ConfigError(f"min_pixels must be >= 0, got {self.min_pixels}")


DETECTOR_CONFIG = CoarseFineConfig(factor=2, small_factor=1, candidate_threshold=0.3, min_candidate_px=16)
"""Coarse-to-fine with the patch detector: on full frames at half resolution (its 4 px cells
then span 8 px of the frame), on windows at full resolution; candidates above 0.3, its speckle
(regions under 16 pixels of the image) left out. Chosen on houston bench perception: on the ray
caster's windows it kept the U-Net's detections and cut its centre error's p90 from 47 to 8 mm."""


@dataclass(frozen=True)
class Box:
    """A full-resolution box of an image: rows y0..y1, columns x0..x1 (end exclusive, px)."""

    y0: int
    y1: int
    x0: int
    x1: int

    @property
    def area(self) -> int:
        return (self.y1 - self.y0) * (self.x1 - self.x0)

    def overlaps(self, other: Box) -> bool:
        return self.y0 < other.y1 and other.y0 < self.y1 and self.x0 < other.x1 and other.x0 < self.x1

    def slices(self) -> tuple[slice, slice]:
        """(rows, columns) of the box in its image: `image[box.slices()]`."""
        return slice(self.y0, self.y1), slice(self.x0, self.x1)

    def union(self, other: Box) -> Box:
        return Box(
            min(self.y0, other.y0), max(self.y1, other.y1), min(self.x0, other.x0), max(self.x1, other.x1)
        )


def _align_down(v: int) -> int:
    return v - v % SIDE_MULTIPLE


def _align_up(v: int, limit: int) -> int:
    return min(limit, v + -v % SIDE_MULTIPLE)


def _merge(boxes: list[tuple[float, Box]]) -> list[tuple[float, Box]]:
    """Overlapping boxes (score, box) joined until none overlap; scores add up."""
    merged = list(boxes)
    joined = True
    while joined:
        joined = False
        for i in range(len(merged)):
            for j in range(i + 1, len(merged)):
                if merged[i][1].overlaps(merged[j][1]):
                    (si, bi), (sj, bj) = merged[i], merged.pop(j)
                    merged[i] = (si + sj, bi.union(bj))
                    joined = True
                    break
            if joined:
                break
    return merged


def candidate_boxes(coarse: np.ndarray, shape: tuple[int, int], config: CoarseFineConfig) -> list[Box]:
    """Full-resolution boxes around the candidates of a coarse probability map (h, w) of an image
    of `shape` (H, W): each component with `margin_px` around it, starts aligned to the
    network's pooling grid, merged where they overlap, capped by `config`'s count and area; the
    most probable (summed coarse probability) first."""
    height, width = shape
    candidates = (coarse > config.candidate_threshold).astype(np.uint8)
    if not candidates.any():
        return []
    scale_y, scale_x = height / coarse.shape[0], width / coarse.shape[1]
    count, labels, stats, _ = cv2.connectedComponentsWithStats(candidates, connectivity=CONNECTIVITY)
    scores = np.bincount(labels.ravel(), weights=coarse.ravel(), minlength=count)
    boxes = []
    for label in range(1, count):
        x, y, w, h, area = (int(v) for v in stats[label, :5])
        if area * scale_y * scale_x < config.min_candidate_px:
            continue
        box = Box(
            _align_down(max(0, int(np.floor(y * scale_y)) - config.margin_px)),
            _align_up(int(np.ceil((y + h) * scale_y)) + config.margin_px, height),
            _align_down(max(0, int(np.floor(x * scale_x)) - config.margin_px)),
            _align_up(int(np.ceil((x + w) * scale_x)) + config.margin_px, width),
        )
        boxes.append((float(scores[label]), box))
    merged = sorted(_merge(boxes), key=lambda sb: -sb[0])
    kept: list[Box] = []
    area_left = config.max_area_fraction * height * width
    for _, box in merged:
        if len(kept) == config.max_boxes or (kept and box.area > area_left):
            continue
        kept.append(box)
        area_left -= box.area
    return kept


class CoarseFineSegmenter:
    """Callable RGB (H, W, 3) uint8 -> needle mask (H, W) bool, as `Segmenter`, segmenting at
    full resolution only near the needle candidates of a pass at 1/`factor` resolution (images
    under `min_pixels`: whole, or at 1/`small_factor`). `segmenter` runs the full-resolution pass (none:
    the shipped weights) and its threshold makes the mask; `detector` the coarse pass (none:
    `segmenter` too), e.g. the cheap patch network ahead of the U-Net."""

    def __init__(
        self,
        segmenter: Segmenter | None = None,
        config: CoarseFineConfig | None = None,
        detector: Segmenter | None = None,
    ) -> None:
        self.segmenter = segmenter or Segmenter()
        self.detector = detector or self.segmenter
        self.config = config or CoarseFineConfig()
        self.threshold = self.segmenter.threshold
        self.last_boxes: list[list[Box]] = []

    @staticmethod
    def _downscaled(rgb: np.ndarray, factor: int) -> np.ndarray:
        if factor == 1:
            return rgb
        h, w = rgb.shape[:2]
        size = (max(1, round(w / factor)), max(1, round(h / factor)))
        return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA)

    def probabilities(self, *images: np.ndarray) -> list[np.ndarray]:
        """(H, W) float32 needle probability of each image: the network's at full resolution
        inside the boxes (`last_boxes`, per image), 0 elsewhere; images below `min_pixels` whole
        (or at `small_factor`)."""
        h, w = images[0].shape[:2]
        factor = self.config.factor
        if h * w < self.config.min_pixels:
            factor = self.config.small_factor
            if not factor:
                self.last_boxes = [[Box(0, im.shape[0], 0, im.shape[1])] for im in images]
                return self.segmenter.probabilities(*images)
        coarse = self.detector.probabilities(*(self._downscaled(im, factor) for im in images))
        out, self.last_boxes = [], []
        for im, prob in zip(images, coarse, strict=True):
            full = np.zeros(im.shape[:2], np.float32)
            boxes = candidate_boxes(prob, im.shape[:2], self.config)
            crops = [np.ascontiguousarray(im[b.slices()]) for b in boxes]
            fine = self.segmenter.probabilities(*crops) if crops else []
            for box, p in zip(boxes, fine, strict=True):
                full[box.slices()] = p
            out.append(full)
            self.last_boxes.append(boxes)
        return out

    def pair(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Masks of a stereo pair; the coarse pass runs the two images as one batch."""
        p_left, p_right = self.probabilities(left, right)
        return p_left > self.threshold, p_right > self.threshold

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        return self.probabilities(rgb)[0] > self.threshold


def detected_segmenter(segmenter: Segmenter) -> CoarseFineSegmenter:
    """`segmenter` behind the shipped patch detector (`DETECTOR_CONFIG`): what the estimator
    runs, on windows and full frames alike."""
    return CoarseFineSegmenter(segmenter, DETECTOR_CONFIG, shipped_segmenter(DETECTOR_WEIGHTS))


def full_frame_segmenter(segment: Callable[[np.ndarray], np.ndarray]) -> Callable[[np.ndarray], np.ndarray]:
    """`segment` as full camera frames run it: a `Segmenter` behind the shipped detector
    (`detected_segmenter`); a segmenter already behind one, or any other segmentation function,
    as it is."""
    return detected_segmenter(segment) if isinstance(segment, Segmenter) else segment
