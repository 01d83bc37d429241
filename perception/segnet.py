"""Needle segmentation at run time: the ONNX export of the segmentation network on ONNX Runtime
(the torch network, for training and export, is `houston.perception.segnet_torch`).

`Segmenter` loads shipped (or given) weights and turns RGB into a needle mask. The model takes
RGB as the cameras give it, (B, H, W, 3) uint8, H and W any multiples of 4 (whole 1280x720
frames and small windows alike), and gives the needle probability (B, 1, H, W) float32.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

from houston.perception.onnx_session import open_session

__all__ = [
    "DEFAULT_THRESHOLD",
    "DEFAULT_WEIGHTS",
    "DETECTOR_WEIGHTS",
    "INPUT_NAME",
    "NO_SIM_WEIGHTS",
    "OUTPUT_NAME",
    "SEGMENTATION_KIND",
    "SIDE_MULTIPLE",
    "Segmenter",
    "WeightsInfo",
    "padded_batch",
    "segmenter_at",
    "shipped_segmenter",
    "shipped_weights",
]

DEFAULT_WEIGHTS = "segnet.pt"
NO_SIM_WEIGHTS = "segnet_nosim.pt"
# The patch network that finds where the needle may be, for the coarse-to-fine pass.
DETECTOR_WEIGHTS = "detector.pt"
# The model's `houston_kind`, its input and its output.
SEGMENTATION_KIND = "segmentation"
INPUT_NAME = "rgb"
OUTPUT_NAME = "probability"
# The networks work on 4x4 cells (the U-Net halves the resolution twice): each side a multiple of this.
SIDE_MULTIPLE = 4
# Needle probability above which a pixel is needle.
DEFAULT_THRESHOLD = 0.5


def shipped_weights(name: str = DEFAULT_WEIGHTS) -> Path:
    """Path of weights shipped with the package (perception/weights/); their ONNX export is
    beside them."""
    return Path(str(resources.files("houston.perception").joinpath("weights", name)))


def padded_batch(images: Sequence[np.ndarray]) -> np.ndarray:
    """Same-sized RGB images (H, W, 3) uint8 as the network's input (B, H', W', 3) uint8, each
    side edge-padded up to a multiple of SIDE_MULTIPLE."""
    h, w = images[0].shape[:2]
    pad = ((0, -h % SIDE_MULTIPLE), (0, -w % SIDE_MULTIPLE), (0, 0))
    if pad[0][1] or pad[1][1]:
        return np.stack([np.pad(im, pad, mode="edge") for im in images])
    return np.stack(images)


@dataclass(frozen=True)
class WeightsInfo:
    """The manifest beside a weights file: how it was made and how well it did."""

    path: Path
    manifest: dict

    @staticmethod
    def read(path: Path) -> WeightsInfo:
        manifest_path = Path(path).with_suffix(".json")
        manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else {}
        return WeightsInfo(Path(path), manifest)


class Segmenter:
    """Callable RGB (H, W, 3) uint8 -> needle mask (H, W) bool, on the CPU; `weights` a .pt
    checkpoint (its export beside it is run) or an .onnx model; `threads` the session's intra-op
    threads (none: `houston.perception.onnx_session.default_threads()`)."""

    def __init__(
        self,
        weights: Path | str | None = None,
        threshold: float = DEFAULT_THRESHOLD,
        threads: int | None = None,
    ) -> None:
        self.path = Path(weights) if weights is not None else shipped_weights()
        self.session, _ = open_session(self.path, "segmentation weights", (SEGMENTATION_KIND,), threads)
        self.threshold = threshold

    def probabilities(self, *images: np.ndarray) -> list[np.ndarray]:
        """(H, W) float32 needle probability of each image; same-sized images run as one batch."""
        h, w = images[0].shape[:2]
        if any(im.shape[:2] != (h, w) for im in images):
            return [p for im in images for p in self.probabilities(im)]
        (probs,) = self.session.run([OUTPUT_NAME], {INPUT_NAME: padded_batch(images)})
        return list(probs[:, 0, :h, :w])

    def pair(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Masks of a stereo pair, segmented together."""
        p_left, p_right = self.probabilities(left, right)
        return p_left > self.threshold, p_right > self.threshold

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        return self.probabilities(rgb)[0] > self.threshold


def shipped_segmenter(name: str = DEFAULT_WEIGHTS) -> Segmenter:
    """The shipped segmenter `name` (segnet.pt, NO_SIM_WEIGHTS for the ablation or
    DETECTOR_WEIGHTS for the needle's candidates), read from
    disk once per process (inference is stateless, so every trial can share it)."""
    return segmenter_at(shipped_weights(name))


@cache
def segmenter_at(weights: Path) -> Segmenter:
    """The segmenter of weights file `weights` (.pt with its export beside it, or .onnx), read
    from disk once per process."""
    return Segmenter(weights)
