"""The grasp-correction classifiers in torch, for training and export (the runtime runs their
ONNX export: `houston.control.grasp_net`): small CNNs (three conv + two fully connected layers)
in voting ensembles of five, one ensemble per axis and arm, each saying + or - along its axis;
and the Shared (x,y) baseline: one network that sees both crops and says both directions."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from torch import nn

from houston.control.grasp_net import NETWORK_VERSION, majority
from houston.core.errors import ConfigError
from houston.perception.segnet_torch import read_checkpoint

__all__ = ["NETS", "GraspNet", "SharedGraspNet", "TorchEnsemble", "crop_tensor"]


def _grid(crop_hw: tuple[int, int]) -> tuple[int, int]:
    """Cells of the last feature map for a crop (H, W): one per 16 x 16 pixels."""
    return max(1, crop_hw[0] // 16), max(1, crop_hw[1] // 16)


def _trunk(width: int, crop_hw: tuple[int, int]) -> nn.Sequential:
    """Three convolutions, each batch-normalised, to a (2*width, H/16, W/16) feature map. Max
    pooling, because a thin wire survives it and fades under averaging; no global pooling,
    because the answer is where the jaws are relative to the wire, which a global average
    erases. Batch normalisation, because without it the same networks underfit their own
    training crops (the measurement is in docs/calibration.md)."""
    return nn.Sequential(
        nn.Conv2d(3, width, 5, stride=2, padding=2),
        nn.BatchNorm2d(width),
        nn.ReLU(inplace=True),
        nn.MaxPool2d(2),
        nn.Conv2d(width, 2 * width, 3, padding=1),
        nn.BatchNorm2d(2 * width),
        nn.ReLU(inplace=True),
        nn.MaxPool2d(2),
        nn.Conv2d(2 * width, 2 * width, 3, padding=1),
        nn.BatchNorm2d(2 * width),
        nn.ReLU(inplace=True),
        nn.AdaptiveMaxPool2d(_grid(crop_hw)),
        nn.Flatten(),
    )


def _features(width: int, crop_hw: tuple[int, int]) -> int:
    rows, cols = _grid(crop_hw)
    return 2 * width * rows * cols


def _head(inputs: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(inputs, 64), nn.ReLU(inplace=True), nn.Dropout(0.3), nn.Linear(64, outputs)
    )


class GraspNet(nn.Module):
    """RGB crop (B, 3, H, W) in [0, 1] -> logits (B, 1) that the arm should move + along the axis;
    `crop_hw` is the crop size (px) it was built for: (140, 200) for x, (200, 70) for y."""

    kind = "axis"
    crops = 1

    def __init__(self, width: int = 16, crop_hw: tuple[int, int] = (140, 200)) -> None:
        super().__init__()
        self.width, self.crop_hw = width, [tuple(crop_hw)]
        self.features = _trunk(width, crop_hw)
        self.head = _head(_features(width, crop_hw), 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


class SharedGraspNet(nn.Module):
    """Both crops, x's (B, 3, 140, 200) and y's (B, 3, 200, 70), -> logits (B, 2) for +x and +y."""

    kind = "shared"
    crops = 2

    def __init__(
        self, width: int = 16, crop_hw_x: tuple[int, int] = (140, 200), crop_hw_y: tuple[int, int] = (200, 70)
    ) -> None:
        super().__init__()
        self.width, self.crop_hw = width, [tuple(crop_hw_x), tuple(crop_hw_y)]
        self.features_x = _trunk(width, crop_hw_x)
        self.features_y = _trunk(width, crop_hw_y)
        self.head = _head(_features(width, crop_hw_x) + _features(width, crop_hw_y), 2)

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.features_x(x), self.features_y(y)], dim=1))


NETS: dict[str, type[GraspNet] | type[SharedGraspNet]] = {"axis": GraspNet, "shared": SharedGraspNet}


def crop_tensor(crops: list[np.ndarray]) -> torch.Tensor:
    """(B, 3, H, W) float tensor of uint8 crops."""
    return torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).float().div(255.0)


class TorchEnsemble:
    """Five (or more) torch networks of one kind voting on the direction along each of their
    outputs: what training makes and saves; the runtime runs its ONNX export
    (`houston.control.grasp_net.Ensemble`)."""

    def __init__(self, nets: Sequence[GraspNet | SharedGraspNet]) -> None:
        if not nets:
            raise ConfigError("an ensemble needs at least one network")
        self.nets = [n.eval() for n in nets]
        self.kind = nets[0].kind

    def votes(self, *crops: np.ndarray) -> np.ndarray:
        """Each member's vote (+1 or -1): (members,) for one output, (members, outputs) for more."""
        if len(crops) != self.nets[0].crops:
            raise ConfigError(
                f"a {self.kind} grasp policy takes {self.nets[0].crops} crop(s), got {len(crops)}"
            )
        x = [crop_tensor([c]) for c in crops]
        with torch.inference_mode():
            v = np.array([np.where(net(*x)[0].numpy() > 0, 1, -1) for net in self.nets])
        return v[:, 0] if v.shape[1] == 1 else v

    def directions(self, *crops: np.ndarray) -> np.ndarray:
        """Majority vote per output: (outputs,) of +1 (move +axis) or -1."""
        return majority(self.votes(*crops).reshape(len(self.nets), -1))

    def direction(self, crop: np.ndarray) -> int:
        """Majority vote of a one-output ensemble: +1 or -1."""
        return int(self.directions(crop)[0])

    def save(self, path: Path, manifest: dict) -> None:
        """Write the ensemble (.pt, its weights in half precision: the votes' signs do not need
        more, and every retrain stays in git history) and its manifest (.json)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "members": [
                    {k: v.half() if v.is_floating_point() else v for k, v in n.state_dict().items()}
                    for n in self.nets
                ],
                "width": self.nets[0].width,
                "crop_hw": [list(hw) for hw in self.nets[0].crop_hw],
                "kind": self.kind,
                "version": NETWORK_VERSION,
            },
            path,
        )
        Path(path).with_suffix(".json").write_text(json.dumps(manifest, indent=2) + "\n")

    @staticmethod
    def load(path: Path) -> TorchEnsemble:
        """Read an ensemble written by `save`."""
        state = read_checkpoint(path, "load grasp policy")
        if not isinstance(state, dict) or "members" not in state or state.get("kind", "axis") not in NETS:
            raise ConfigError(f"{path} is not a HOUSTON grasp-policy ensemble")
        net_type = NETS[state.get("kind", "axis")]
        nets = []
        if state.get("version", 0) != NETWORK_VERSION:
            raise ConfigError(
                f"{path} was trained for an older grasp network (version {state.get('version', 'none')},"
                f" this is {NETWORK_VERSION}); retrain it"
            )
        for member in state["members"]:
            net = net_type(int(state["width"]), *((int(hw[0]), int(hw[1])) for hw in state["crop_hw"]))
            try:
                net.load_state_dict(member)
            except RuntimeError as exc:
                raise ConfigError(f"{path} does not match this version's grasp network: {exc}") from None
            nets.append(net)
        return TorchEnsemble(nets)
