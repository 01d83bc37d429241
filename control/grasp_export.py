"""Export of a grasp-policy ensemble (.pt) to one ONNX model of all its members (needs the
`train` extra), and of any shipped checkpoint by what it holds.

ONNX has no adaptive max pooling onto a grid that does not divide the feature map (the x crop's
17 x 25 cells onto 8 x 12), so the export replaces each `AdaptiveMaxPool2d` by the same bins
taken row-wise then column-wise (a max over a rectangle is the max of its rows' maxima: the same
numbers exactly).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import torch
from torch import nn

from houston.control.grasp_net import INPUT_NAMES, KINDS, NETWORK_VERSION, OUTPUT_NAME, VERSION_KEY
from houston.control.grasp_net_torch import GraspNet, SharedGraspNet, TorchEnsemble
from houston.core.errors import ConfigError
from houston.perception.onnx_export import export_onnx, export_segmentation
from houston.perception.onnx_session import onnx_path
from houston.perception.segnet_torch import is_segmentation_checkpoint, read_checkpoint

__all__ = [
    "EXAMPLE_BATCH",
    "MAX_BATCH",
    "SeparableAdaptiveMaxPool2d",
    "export_checkpoint",
    "export_ensemble",
    "members_module",
]

# The batch an ensemble is traced with (any batch works afterwards) and the largest it takes.
EXAMPLE_BATCH = 2
MAX_BATCH = 4096


def _bins(size: int, cells: int) -> list[tuple[int, int]]:
    """The [start, end) rows of each of `cells` adaptive-pooling bins over `size` rows."""
    return [(math.floor(i * size / cells), math.ceil((i + 1) * size / cells)) for i in range(cells)]


class SeparableAdaptiveMaxPool2d(nn.Module):
    """`nn.AdaptiveMaxPool2d(out_hw)` on a (B, C, *in_hw) input, as slices and reductions."""

    def __init__(self, in_hw: tuple[int, int], out_hw: tuple[int, int]) -> None:
        super().__init__()
        self.rows, self.cols = _bins(in_hw[0], out_hw[0]), _bins(in_hw[1], out_hw[1])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = torch.cat([x[:, :, a:b, :].amax(dim=2, keepdim=True) for a, b in self.rows], dim=2)
        return torch.cat([x[:, :, :, a:b].amax(dim=3, keepdim=True) for a, b in self.cols], dim=3)


def _exportable(net: GraspNet | SharedGraspNet) -> nn.Module:
    """A copy of `net` with its adaptive poolings made separable for its crop sizes."""
    net = copy.deepcopy(net).eval()
    pools = [m for m in net.modules() if isinstance(m, nn.AdaptiveMaxPool2d)]
    sizes: dict[int, tuple[tuple[int, int], tuple[int, int]]] = {}

    def record(module: nn.Module, args: tuple[torch.Tensor, ...], out: torch.Tensor) -> None:
        (h, w), (rows, cols) = args[0].shape[2:], out.shape[2:]
        sizes[id(module)] = ((int(h), int(w)), (int(rows), int(cols)))

    hooks = [m.register_forward_hook(record) for m in pools]
    with torch.no_grad():
        net(*(torch.zeros(1, 3, *hw) for hw in net.crop_hw))
    for hook in hooks:
        hook.remove()
    for parent in list(net.modules()):
        for name, child in parent.named_children():
            if isinstance(child, nn.AdaptiveMaxPool2d):
                setattr(parent, name, SeparableAdaptiveMaxPool2d(*sizes[id(child)]))
    return net


class _AxisMembers(nn.Module):
    """Every member on one crop: (B, 3, H, W) -> logits (B, members, 1)."""

    def __init__(self, nets: list[nn.Module]) -> None:
        super().__init__()
        self.members = nn.ModuleList(nets)

    def forward(self, crop: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(crop) for m in self.members], dim=1)


class _SharedMembers(nn.Module):
    """Every member on both crops: -> logits (B, members, 2)."""

    def __init__(self, nets: list[nn.Module]) -> None:
        super().__init__()
        self.members = nn.ModuleList(nets)

    def forward(self, crop_x: torch.Tensor, crop_y: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(crop_x, crop_y) for m in self.members], dim=1)


def members_module(ensemble: TorchEnsemble) -> nn.Module:
    """One module computing every member's logits (B, members, outputs), as exported."""
    nets = [_exportable(n) for n in ensemble.nets]
    return (_SharedMembers if ensemble.kind == "shared" else _AxisMembers)(nets).eval()


def export_ensemble(weights: Path, out: Path | None = None) -> Path:
    """Export an ensemble checkpoint (.pt) to `out` (default: the .onnx beside it), the batch
    dynamic; returns the model's path."""
    weights = Path(weights)
    out = Path(out) if out is not None else onnx_path(weights)
    ensemble = TorchEnsemble.load(weights)
    hws = ensemble.nets[0].crop_hw
    generator = torch.Generator().manual_seed(0)
    example = [torch.rand(EXAMPLE_BATCH, 3, *hw, generator=generator) for hw in hws]
    batch = torch.export.Dim("batch", min=1, max=MAX_BATCH)
    export_onnx(
        members_module(ensemble),
        example,
        INPUT_NAMES[ensemble.kind],
        [OUTPUT_NAME],
        [{0: batch} for _ in hws],
        weights,
        out,
        KINDS[ensemble.kind],
        {VERSION_KEY: str(NETWORK_VERSION), "houston_members": str(len(ensemble.nets))},
    )
    return out


def export_checkpoint(weights: Path, out: Path | None = None) -> Path:
    """Export a checkpoint of either kind, segmentation weights or a grasp-policy ensemble;
    returns the model's path. ConfigError on a file that is neither."""
    weights = Path(weights)
    state = read_checkpoint(weights, "read")
    if is_segmentation_checkpoint(state):
        return export_segmentation(weights, out)
    if isinstance(state, dict) and "members" in state:
        return export_ensemble(weights, out)
    raise ConfigError(f"{weights} is neither segmentation weights nor a grasp-policy ensemble")
