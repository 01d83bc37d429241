"""The needle segmentation network: a small fully convolutional U-Net in torch.

Three resolutions (full, 1/2, 1/4) with skip connections keep the 2-4 px wide wire; with the
default width of 8 channels it has about 30 k parameters and runs on a CPU core in real time on
windows around the gripper. `Segmenter` loads shipped weights and turns RGB into a mask.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from torch import nn

from houston.core.errors import ConfigError

DEFAULT_WEIGHTS = "segnet.pt"
NO_SIM_WEIGHTS = "segnet_nosim.pt"


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class SegNet(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> needle logits (B, 1, H, W); H and W multiples of 4."""

    def __init__(self, width: int = 8) -> None:
        super().__init__()
        self.width = width
        self.enc1 = _block(3, width)
        self.enc2 = _block(width, 2 * width)
        self.enc3 = _block(2 * width, 4 * width)
        self.dec2 = _block(6 * width, 2 * width)
        self.dec1 = _block(3 * width, width)
        self.head = nn.Conv2d(width, 1, 1)
        self.pool = nn.MaxPool2d(2)
        self.up = nn.Upsample(scale_factor=2, mode="bilinear", align_corners=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        e1 = self.enc1(x)
        e2 = self.enc2(self.pool(e1))
        e3 = self.enc3(self.pool(e2))
        d2 = self.dec2(torch.cat([self.up(e3), e2], dim=1))
        d1 = self.dec1(torch.cat([self.up(d2), e1], dim=1))
        return self.head(d1)


def to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """(H, W, 3) uint8 -> (1, 3, H, W) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1).float().div(255.0).unsqueeze(0)


def shipped_weights(name: str = DEFAULT_WEIGHTS) -> Path:
    """Path of weights shipped with the package (perception/weights/)."""
    return Path(str(resources.files("houston.perception").joinpath("weights", name)))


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
    """Callable RGB (H, W, 3) uint8 -> needle mask (H, W) bool, on the CPU."""

    def __init__(
        self, weights: Path | str | None = None, threshold: float = 0.5, threads: int | None = None
    ) -> None:
        path = Path(weights) if weights is not None else shipped_weights()
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except OSError as exc:
            raise ConfigError(f"cannot load segmentation weights {path}: {exc.strerror or exc}") from None
        except Exception as exc:  # torch.load raises anything on a file that is not a checkpoint
            kind = type(exc).__name__
            raise ConfigError(f"cannot load segmentation weights {path}: not a checkpoint ({kind})") from None
        if not isinstance(state, dict) or "model" not in state or "width" not in state:
            raise ConfigError(f"{path} is not a HOUSTON segmentation checkpoint")
        self.net = SegNet(int(state["width"]))
        self.net.load_state_dict(state["model"])
        # channels-last convolutions run about twice as fast on the CPU.
        self.net = self.net.eval().to(memory_format=torch.channels_last)
        self.threshold = threshold
        self.path = path
        if threads is not None:
            torch.set_num_threads(threads)

    def probabilities(self, *images: np.ndarray) -> list[np.ndarray]:
        """(H, W) float32 needle probability of each image; same-sized images run as one batch."""
        h, w = images[0].shape[:2]
        if any(im.shape[:2] != (h, w) for im in images):
            return [p for im in images for p in self.probabilities(im)]
        ph, pw = -h % 4, -w % 4
        batch = torch.cat([to_tensor(np.pad(im, ((0, ph), (0, pw), (0, 0)), mode="edge")) for im in images])
        batch = batch.contiguous(memory_format=torch.channels_last)
        with torch.inference_mode():
            probs = torch.sigmoid(self.net(batch)[:, 0, :h, :w]).numpy()
        return list(probs)

    def pair(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Masks of a stereo pair, segmented together."""
        p_left, p_right = self.probabilities(left, right)
        return p_left > self.threshold, p_right > self.threshold

    def __call__(self, rgb: np.ndarray) -> np.ndarray:
        return self.probabilities(rgb)[0] > self.threshold


@cache
def shipped_segmenter(name: str = DEFAULT_WEIGHTS) -> Segmenter:
    """The shipped segmenter `name` (segnet.pt, or NO_SIM_WEIGHTS for the ablation), read from
    disk once per process (inference is stateless, so every trial can share it)."""
    return Segmenter(shipped_weights(name))
