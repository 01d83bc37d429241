"""The needle segmentation networks in torch, for training and export (inference runs their ONNX
export: `houston.perception.segnet`), by name in `ARCHITECTURES`:

- `unet` (the default: the shipped segmentation weights): a small U-Net, three resolutions
  (full, 1/2, 1/4) with skip connections; 7.1 k multiply-adds per pixel at width 8 (30 k
  parameters).
- `patch` (the shipped full-frame detector): works on 4x4-pixel cells. A stride-4 4x4
  convolution reads each cell's 48 values, four depthwise-separable residual blocks
  (dilations 1, 2, 4, 8; a receptive field of ~125 px) mix the cells around it, and a 1x1
  convolution gives each cell its 16 pixels' logits (depth to space). 456 multiply-adds per
  pixel at width 32 (7.9 k parameters), a sixteenth of the U-Net's.

On a CPU the U-Net's full-resolution feature maps are its cost (each 3x3 convolution at full
resolution takes ~55 ms on a 1280x720 pair); the patch network has none, ~13x faster, but its
masks are coarser (held-out IoU 0.35 against 0.66) and speckled on grainy drapes, so it finds
where to look and the U-Net segments there (`houston.perception.coarse_fine`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from houston.core.errors import ConfigError

# The patch network's cell: pixels per side that one position of its feature map stands for.
CELL_PX = 4
# The patch network's residual blocks, one per dilation (cells).
PATCH_DILATIONS = (1, 2, 4, 8)

__all__ = [
    "ARCHITECTURES",
    "CELL_PX",
    "DEFAULT_ARCHITECTURE",
    "DEFAULT_WIDTHS",
    "PatchNet",
    "SegmentationNet",
    "UNet",
    "batch_tensor",
    "checkpoint_state",
    "is_segmentation_checkpoint",
    "load_segnet",
    "make_segnet",
    "read_checkpoint",
    "to_tensor",
]


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class UNet(nn.Module):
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

    def input_conv(self) -> nn.Conv2d:
        """The convolution that reads the RGB input (the export folds the input's scale into it)."""
        return self.enc1[0]


class _Residual(nn.Module):
    """x + (depthwise 3x3 dilated, BN, ReLU, pointwise 1x1, BN)(x), then ReLU; channels kept."""

    def __init__(self, channels: int, dilation: int) -> None:
        super().__init__()
        self.branch = nn.Sequential(
            nn.Conv2d(
                channels, channels, 3, padding=dilation, dilation=dilation, groups=channels, bias=False
            ),
            nn.BatchNorm2d(channels),
            nn.ReLU(inplace=True),
            nn.Conv2d(channels, channels, 1, bias=False),
            nn.BatchNorm2d(channels),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(x + self.branch(x))


class PatchNet(nn.Module):
    """RGB (B, 3, H, W) in [0, 1] -> needle logits (B, 1, H, W); H and W multiples of CELL_PX."""

    def __init__(self, width: int = 32) -> None:
        super().__init__()
        self.width = width
        self.stem = nn.Sequential(
            nn.Conv2d(3, width, CELL_PX, stride=CELL_PX, bias=False),
            nn.BatchNorm2d(width),
            nn.ReLU(inplace=True),
        )
        self.body = nn.Sequential(*(_Residual(width, d) for d in PATCH_DILATIONS))
        self.head = nn.Conv2d(width, CELL_PX * CELL_PX, 1)
        self.to_pixels = nn.PixelShuffle(CELL_PX)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.to_pixels(self.head(self.body(self.stem(x))))

    def input_conv(self) -> nn.Conv2d:
        """The convolution that reads the RGB input (the export folds the input's scale into it)."""
        return self.stem[0]


SegmentationNet = UNet | PatchNet
ARCHITECTURES: dict[str, type[UNet] | type[PatchNet]] = {"patch": PatchNet, "unet": UNet}
"""The segmentation networks by the name a checkpoint's `arch` holds."""
DEFAULT_ARCHITECTURE = "unet"
DEFAULT_WIDTHS = {"patch": 32, "unet": 8}
"""Each architecture's channel width when none is asked for."""
# Checkpoints written before `arch` was stored are U-Nets.
_LEGACY_ARCHITECTURE = "unet"


def make_segnet(arch: str, width: int) -> SegmentationNet:
    """A fresh network of architecture `arch` (a key of ARCHITECTURES) and channel `width`."""
    if arch not in ARCHITECTURES:
        raise ConfigError(f"unknown segmentation architecture {arch!r}: one of {', '.join(ARCHITECTURES)}")
    return ARCHITECTURES[arch](width)


def checkpoint_state(net: SegmentationNet) -> dict:
    """What a segmentation checkpoint holds: the weights, the width and the architecture's name."""
    arch = next(name for name, cls in ARCHITECTURES.items() if isinstance(net, cls))
    return {"model": net.state_dict(), "width": net.width, "arch": arch}


def to_tensor(rgb: np.ndarray) -> torch.Tensor:
    """(H, W, 3) uint8 -> (1, 3, H, W) float in [0, 1]."""
    return batch_tensor(np.asarray(rgb)[None])


def batch_tensor(batch: np.ndarray) -> torch.Tensor:
    """(B, H, W, 3) uint8 (the runtime model's input) -> (B, 3, H, W) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(batch)).permute(0, 3, 1, 2).float().div(255.0)


def read_checkpoint(path: Path, action: str) -> Any:
    """What a torch checkpoint file holds (tensors and plain values only); ConfigError
    "cannot {action} {path}: ..." on a file that cannot be read or is not a checkpoint."""
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except OSError as exc:
        raise ConfigError(f"cannot {action} {path}: {exc.strerror or exc}") from None
    except Exception as exc:  # torch.load raises anything on a file that is not a checkpoint
        raise ConfigError(f"cannot {action} {path}: not a checkpoint ({type(exc).__name__})") from None


def load_segnet(path: Path) -> SegmentationNet:
    """The network of a checkpoint written by `houston train segmentation`, in eval mode;
    ConfigError on a file that is not one."""
    path = Path(path)
    state = read_checkpoint(path, "load segmentation weights")
    if not is_segmentation_checkpoint(state):
        raise ConfigError(f"{path} is not a HOUSTON segmentation checkpoint")
    net = make_segnet(str(state.get("arch", _LEGACY_ARCHITECTURE)), int(state["width"]))
    try:
        net.load_state_dict(state["model"])
    except RuntimeError:
        raise ConfigError(
            f"{path}: its weights do not fit a {type(net).__name__} of width {net.width}"
        ) from None
    return net.eval()


def is_segmentation_checkpoint(state: object) -> bool:
    """Whether a loaded checkpoint is segmentation weights (a dict with `model` and `width`)."""
    return isinstance(state, dict) and "model" in state and "width" in state
