"""The needle segmentation network in torch, for training and export (inference runs its ONNX
export: `houston.perception.segnet`): a small fully convolutional U-Net.

Three resolutions (full, 1/2, 1/4) with skip connections keep the 2-4 px wide wire; with the
default width of 8 channels it has about 30 k parameters and runs on a CPU core in real time on
windows around the gripper.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from houston.core.errors import ConfigError

__all__ = ["SegNet", "is_segmentation_checkpoint", "load_segnet", "read_checkpoint", "to_tensor"]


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


def read_checkpoint(path: Path, action: str) -> Any:
    """What a torch checkpoint file holds (tensors and plain values only); ConfigError
    "cannot {action} {path}: ..." on a file that cannot be read or is not a checkpoint."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except OSError as exc:
        raise ConfigError(f"cannot {action} {path}: {exc.strerror or exc}") from None
    except Exception as exc:  # torch.load raises anything on a file that is not a checkpoint
        raise ConfigError(f"cannot {action} {path}: not a checkpoint ({type(exc).__name__})") from None


def load_segnet(path: Path) -> SegNet:
    """The network of a checkpoint written by `houston train segmentation`, in eval mode;
    ConfigError on a file that is not one."""
    path = Path(path)
    state = read_checkpoint(path, "load segmentation weights")
    if not is_segmentation_checkpoint(state):
        raise ConfigError(f"{path} is not a HOUSTON segmentation checkpoint")
    net = SegNet(int(state["width"]))
    net.load_state_dict(state["model"])
    return net.eval()


def is_segmentation_checkpoint(state: object) -> bool:
    """Whether a loaded checkpoint is segmentation weights (a dict with `model` and `width`)."""
    return isinstance(state, dict) and "model" in state and "width" in state
