"""The grasp-correction classifiers: small CNNs (three conv + two fully connected layers) in
voting ensembles of five, one ensemble per axis and arm, each saying + or - along its axis."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from torch import nn

from houston.control.errors import ConfigError


class GraspNet(nn.Module):
    """RGB crop (B, 3, H, W) in [0, 1] -> logit (B,) that the arm should move + along the axis."""

    def __init__(self, width: int = 16) -> None:
        super().__init__()
        self.width = width
        self.features = nn.Sequential(
            nn.AvgPool2d(2),  # half resolution: the wire stays visible, training is 4x cheaper
            nn.Conv2d(3, width, 5, stride=2, padding=2),
            nn.ReLU(inplace=True),
            nn.Conv2d(width, 2 * width, 3, stride=2, padding=1),
            nn.ReLU(inplace=True),
            nn.Conv2d(2 * width, 2 * width, 3, stride=2, padding=1),
            nn.ReLU(inplace=True),
            nn.AdaptiveAvgPool2d((4, 4)),
        )
        self.head = nn.Sequential(
            nn.Flatten(), nn.Linear(32 * width, 64), nn.ReLU(inplace=True), nn.Linear(64, 1)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))[:, 0]


def crop_tensor(crops: list[np.ndarray]) -> torch.Tensor:
    """(B, 3, H, W) float tensor of uint8 crops."""
    return torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).float().div(255.0)


class Ensemble:
    """Five (or more) GraspNets voting on the direction along one axis."""

    def __init__(self, nets: list[GraspNet]) -> None:
        if not nets:
            raise ConfigError("an ensemble needs at least one network")
        self.nets = [n.eval() for n in nets]

    def votes(self, crop: np.ndarray) -> np.ndarray:
        """Each member's vote (+1 or -1)."""
        x = crop_tensor([crop])
        with torch.inference_mode():
            return np.array([1 if float(net(x)[0]) > 0 else -1 for net in self.nets])

    def direction(self, crop: np.ndarray) -> int:
        """Majority vote: +1 (move +axis) or -1."""
        return 1 if self.votes(crop).sum() > 0 else -1

    def save(self, path: Path, manifest: dict) -> None:
        """Write the ensemble (.pt) and its manifest (.json)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {"members": [n.state_dict() for n in self.nets], "width": self.nets[0].width},
            path,
        )
        Path(path).with_suffix(".json").write_text(json.dumps(manifest, indent=2) + "\n")

    @staticmethod
    def load(path: Path) -> Ensemble:
        """Read an ensemble written by `save`."""
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, ValueError) as exc:
            raise ConfigError(f"cannot load grasp policy {path}: {exc}") from None
        if not isinstance(state, dict) or "members" not in state:
            raise ConfigError(f"{path} is not a HOUSTON grasp-policy ensemble")
        nets = []
        for member in state["members"]:
            net = GraspNet(int(state["width"]))
            net.load_state_dict(member)
            nets.append(net)
        return Ensemble(nets)


def shipped_policy(arm: str, axis: str) -> Path:
    """Path of the shipped ensemble for an arm (PSM1/PSM2) and axis (x/y)."""
    return Path(str(resources.files("houston.control").joinpath("weights", f"grasp_{arm}_{axis}.pt")))
