"""The grasp-correction classifiers: small CNNs (three conv + two fully connected layers) in
voting ensembles of five, one ensemble per axis and arm, each saying + or - along its axis;
and the Shared (x,y) baseline: one network that sees both crops and says both directions."""

from __future__ import annotations

import json
import pickle
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from torch import nn

from houston.control.errors import ConfigError


def _trunk(width: int, pool: int) -> nn.Sequential:
    """Three convolutions to a (2*width, 4, 4) feature map, after averaging `pool` x `pool`
    pixels (1: full resolution; 2: four times cheaper, but the 0.8 mm wire gets faint)."""
    return nn.Sequential(
        nn.AvgPool2d(pool) if pool > 1 else nn.Identity(),
        nn.Conv2d(3, width, 5, stride=2, padding=2),
        nn.ReLU(inplace=True),
        nn.Conv2d(width, 2 * width, 3, stride=2, padding=1),
        nn.ReLU(inplace=True),
        nn.Conv2d(2 * width, 2 * width, 3, stride=2, padding=1),
        nn.ReLU(inplace=True),
        nn.AdaptiveAvgPool2d((4, 4)),
        nn.Flatten(),
    )


def _head(inputs: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inputs, 64), nn.ReLU(inplace=True), nn.Linear(64, outputs))


class GraspNet(nn.Module):
    """RGB crop (B, 3, H, W) in [0, 1] -> logits (B, 1) that the arm should move + along the axis."""

    kind = "axis"
    crops = 1

    def __init__(self, width: int = 16, pool: int = 2) -> None:
        super().__init__()
        self.width, self.pool = width, pool
        self.features = _trunk(width, pool)
        self.head = _head(32 * width, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.features(x))


class SharedGraspNet(nn.Module):
    """Both crops, x's (B, 3, 140, 200) and y's (B, 3, 200, 70), -> logits (B, 2) for +x and +y."""

    kind = "shared"
    crops = 2

    def __init__(self, width: int = 16, pool: int = 2) -> None:
        super().__init__()
        self.width, self.pool = width, pool
        self.features_x = _trunk(width, pool)
        self.features_y = _trunk(width, pool)
        self.head = _head(64 * width, 2)

    def forward(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.head(torch.cat([self.features_x(x), self.features_y(y)], dim=1))


NETS: dict[str, type[GraspNet] | type[SharedGraspNet]] = {"axis": GraspNet, "shared": SharedGraspNet}


def crop_tensor(crops: list[np.ndarray]) -> torch.Tensor:
    """(B, 3, H, W) float tensor of uint8 crops."""
    return torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).float().div(255.0)


class Ensemble:
    """Five (or more) networks of one kind voting on the direction along each of their outputs."""

    def __init__(self, nets: list[GraspNet] | list[SharedGraspNet]) -> None:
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
        v = self.votes(*crops).reshape(len(self.nets), -1)
        return np.where(v.sum(axis=0) > 0, 1, -1)

    def direction(self, crop: np.ndarray) -> int:
        """Majority vote of a one-output ensemble: +1 or -1."""
        return int(self.directions(crop)[0])

    def save(self, path: Path, manifest: dict) -> None:
        """Write the ensemble (.pt) and its manifest (.json)."""
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        torch.save(
            {
                "members": [n.state_dict() for n in self.nets],
                "width": self.nets[0].width,
                "pool": self.nets[0].pool,
                "kind": self.kind,
            },
            path,
        )
        Path(path).with_suffix(".json").write_text(json.dumps(manifest, indent=2) + "\n")

    @staticmethod
    def load(path: Path) -> Ensemble:
        """Read an ensemble written by `save`."""
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError, ValueError, pickle.UnpicklingError) as exc:
            raise ConfigError(f"cannot load grasp policy {path}: {exc}") from None
        if not isinstance(state, dict) or "members" not in state or state.get("kind", "axis") not in NETS:
            raise ConfigError(f"{path} is not a HOUSTON grasp-policy ensemble")
        net_type = NETS[state.get("kind", "axis")]
        nets = []
        for member in state["members"]:
            net = net_type(int(state["width"]), int(state.get("pool", 2)))
            try:
                net.load_state_dict(member)
            except RuntimeError as exc:
                raise ConfigError(f"{path} does not match this version's grasp network: {exc}") from None
            nets.append(net)
        return Ensemble(nets)


@cache
def load_shipped(arm: str, axis: str) -> Ensemble:
    """The shipped ensemble for an arm and axis, read from disk once per process (ensembles
    are stateless at inference, so every trial can share it)."""
    return Ensemble.load(shipped_policy(arm, axis))


def shipped_policy(arm: str, axis: str) -> Path:
    """Path of the shipped ensemble for an arm (PSM1/PSM2) and axis (x, y, or xy for Shared)."""
    return Path(str(resources.files("houston.control").joinpath("weights", f"grasp_{arm}_{axis}.pt")))
