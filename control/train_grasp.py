"""`houston train grasp`: voting ensembles of five classifiers per arm and axis.

Each member trains on its own bootstrap sample of the demonstrations; the held-out split
gives the ensemble's accuracy, written to the manifest beside the weights.
"""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from houston.control.crops import AXES
from houston.control.demos import DemoDataset
from houston.control.errors import ConfigError
from houston.control.grasp_net import Ensemble, GraspNet, crop_tensor
from houston.sim.config import ARM_NAMES


@dataclass(frozen=True)
class GraspTrainConfig:
    """Members per ensemble, epochs, batch size, learning rate, held-out fraction, seed."""

    members: int = 5
    epochs: int = 8
    batch_size: int = 32
    lr: float = 2e-3
    val_fraction: float = 0.15
    width: int = 16
    seed: int = 0
    threads: int = 2

    def __post_init__(self) -> None:
        if self.members < 1 or self.epochs < 1 or self.batch_size < 1:
            raise ConfigError("train grasp: members, epochs and batch_size must be >= 1")


def _augment(x: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    gain = torch.from_numpy(rng.uniform(0.8, 1.2, (x.shape[0], 1, 1, 1))).float()
    return (x * gain).clamp(0, 1)


def train_member(crops: list[np.ndarray], labels: np.ndarray, cfg: GraspTrainConfig, seed: int) -> GraspNet:
    """One classifier on a bootstrap sample."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    net = GraspNet(cfg.width)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    idx_all = rng.integers(len(crops), size=len(crops))
    x_all = crop_tensor([crops[i] for i in idx_all])
    y_all = torch.from_numpy((labels[idx_all] > 0).astype(np.float32))
    net.train()
    for _ in range(cfg.epochs):
        order = rng.permutation(len(idx_all))
        for start in range(0, len(order), cfg.batch_size):
            b = order[start : start + cfg.batch_size]
            loss = nn.functional.binary_cross_entropy_with_logits(net(_augment(x_all[b], rng)), y_all[b])
            opt.zero_grad()
            loss.backward()
            opt.step()
    return net.eval()


def accuracy(ensemble: Ensemble, crops: list[np.ndarray], labels: np.ndarray) -> float:
    """Fraction of crops whose majority vote matches the label."""
    if not len(crops):
        return float("nan")
    return float(np.mean([ensemble.direction(c) == y for c, y in zip(crops, labels, strict=True)]))


def train_grasp(data: Path, out_dir: Path, cfg: GraspTrainConfig, progress: bool = True) -> dict[str, dict]:
    """Train and write out_dir/grasp_{arm}_{axis}.pt (+ .json) for both arms and axes."""
    torch.set_num_threads(cfg.threads)
    dataset = DemoDataset(data)
    manifests: dict[str, dict] = {}
    jobs = [(arm, axis) for arm in ARM_NAMES for axis in AXES]
    for j, (arm, axis) in enumerate(tqdm(jobs, desc="train grasp", disable=not progress, unit="ensemble")):
        crops, labels = dataset.load(arm, axis)
        if len(crops) < 10:
            raise ConfigError(
                f"only {len(crops)} demonstrations for {arm} {axis} in {data}; run `houston collect`"
            )
        order = np.random.default_rng([cfg.seed, j]).permutation(len(crops))
        n_val = max(1, round(cfg.val_fraction * len(crops)))
        val, train = order[:n_val], order[n_val:]
        t0 = time.time()
        members = [
            train_member([crops[i] for i in train], labels[train], cfg, seed=cfg.seed * 100 + j * 10 + m)
            for m in range(cfg.members)
        ]
        ensemble = Ensemble(members)
        manifest = {
            "arm": arm,
            "axis": axis,
            "config": asdict(cfg),
            "train_samples": len(train),
            "val_samples": len(val),
            "val_accuracy": round(accuracy(ensemble, [crops[i] for i in val], labels[val]), 4),
            "train_seconds": round(time.time() - t0, 1),
            "data": str(data),
            "command": f"houston train grasp --data {data} --out {out_dir}",
            "machine": f"{platform.machine()}, torch {torch.__version__}, {cfg.threads} CPU threads",
        }
        ensemble.save(Path(out_dir) / f"grasp_{arm}_{axis}.pt", manifest)
        manifests[f"{arm}_{axis}"] = manifest
    return manifests
