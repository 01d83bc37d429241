"""`houston train grasp`: voting ensembles of five classifiers per arm and axis, and the Shared
(x,y) baseline (one network on both crops) per arm.

Each member trains on its own bootstrap sample of the demonstrations; each ensemble is written
as a checkpoint (.pt) and its ONNX export (.onnx) for the runtime. The held-out split is by
demonstration (whole scenes), so the accuracy written to the manifest is on scenes the
ensemble never saw.
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from houston.control.crops import AXES
from houston.control.demos import COLLECT_MANIFEST, DemoDataset
from houston.control.grasp_export import export_ensemble
from houston.control.grasp_net import policy_path
from houston.control.grasp_net_torch import NETS, GraspNet, SharedGraspNet, TorchEnsemble
from houston.control.grasp_train_config import GraspTrainConfig, ensemble_jobs
from houston.core.errors import ConfigError

# Held-out accuracy is also reported on the offsets at least this far from the goal (mm): the
# accuracy that matters, since near the goal either answer moves the jaws under the 0.2 mm stop.
FAR_OFFSET_MM = 1.0
FAR_ACCURACY_KEY = f"val_accuracy_offset_ge_{FAR_OFFSET_MM:g}mm"
# Demonstrations of one ensemble: entries, crops, labels (N, outputs) and offsets (N, outputs, mm).
Samples = tuple[list[dict[str, Any]], list[tuple[np.ndarray, ...]], np.ndarray, np.ndarray]


def _uint8_tensor(crops: list[np.ndarray]) -> torch.Tensor:
    return torch.from_numpy(np.stack(crops)).permute(0, 3, 1, 2).contiguous()


def _batch(x: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    gain = torch.from_numpy(rng.uniform(0.8, 1.2, (x.shape[0], 1, 1, 1))).float()
    return (x.float().div(255.0) * gain).clamp(0, 1)


def mirror_batch(
    crops: list[torch.Tensor], targets: torch.Tensor, axes: tuple[str, ...], rng: np.random.Generator
) -> tuple[list[torch.Tensor], torch.Tensor]:
    """Mirror a random half of each crop along its axis and flip that axis's label: world x runs
    along the inclined camera's rows, world y along the overhead camera's columns, so the mirror
    image of a jaw left of the wire is a jaw right of it. This leaves the networks no prior
    direction to learn (an arm's usual error), only the jaws relative to the wire."""
    crops, targets = list(crops), targets.clone()
    for c, axis in enumerate(axes):
        flip = torch.from_numpy(rng.random(len(targets)) < 0.5)
        crops[c] = torch.where(flip[:, None, None, None], crops[c].flip(3 if axis == "x" else 2), crops[c])
        targets[flip, c] = 1.0 - targets[flip, c]
    return crops, targets


def train_member(
    kind: str,
    inputs: list[torch.Tensor],
    labels: np.ndarray,
    cfg: GraspTrainConfig,
    seed: int,
    axes: tuple[str, ...],
    held_out: tuple[list[torch.Tensor], np.ndarray] | None = None,
    on_epoch: Callable[[], None] = lambda: None,
) -> tuple[GraspNet | SharedGraspNet, list[dict[str, float]]]:
    """One network of `kind` on a bootstrap sample: inputs are (N, 3, H, W) uint8 per crop,
    labels (N, outputs) of +1/-1, `axes` the axis of each crop; with its learning curve, one entry
    per epoch: the mean training loss and, given `held_out` (inputs, labels), this network's
    accuracy on them. `on_epoch()` after each epoch (it may raise to stop the training)."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    net = NETS[kind](cfg.width, *((x.shape[2], x.shape[3]) for x in inputs))
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    idx = rng.integers(len(labels), size=len(labels))
    batches = -(-len(idx) // cfg.batch_size)
    schedule = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=cfg.epochs * batches)
    targets = torch.from_numpy((labels > 0).astype(np.float32))
    curve: list[dict[str, float]] = []
    for epoch in range(cfg.epochs):
        net.train()
        order = idx[rng.permutation(len(idx))]
        losses = []
        for start in range(0, len(order), cfg.batch_size):
            b = torch.from_numpy(order[start : start + cfg.batch_size])
            crops, target = [_batch(x[b], rng) for x in inputs], targets[b]
            if cfg.mirror:
                crops, target = mirror_batch(crops, target, axes, rng)
            loss = nn.functional.binary_cross_entropy_with_logits(net(*crops), target)
            opt.zero_grad()
            loss.backward()
            opt.step()
            schedule.step()
            losses.append(float(loss.detach()))
        point = {"epoch": epoch + 1, "train_loss": round(float(np.mean(losses)), 4)}
        if held_out is not None and len(held_out[1]):
            point["val_accuracy"] = round(_member_accuracy(net.eval(), *held_out), 4)
        curve.append(point)
        on_epoch()
    return net.eval(), curve


def _member_accuracy(net: nn.Module, inputs: list[torch.Tensor], labels: np.ndarray) -> float:
    """One network's accuracy (fraction of (sample, output) pairs) on uint8 inputs."""
    with torch.no_grad():
        logits = net(*[x.float().div(255.0) for x in inputs]).numpy()
    return float(np.mean(np.where(logits > 0, 1, -1) == labels.reshape(logits.shape)))


def accuracy(
    ensemble: TorchEnsemble,
    crops: list[tuple[np.ndarray, ...]],
    labels: np.ndarray,
    mask: np.ndarray | None = None,
) -> float:
    """Fraction of (sample, output) pairs whose majority vote matches the label (N, outputs),
    over the pairs `mask` (N, outputs) selects (all by default); nan if none."""
    if not len(crops):
        return float("nan")
    votes = np.array([ensemble.directions(*c) for c in crops])
    right = votes == labels.reshape(votes.shape)
    chosen = np.ones_like(right) if mask is None else np.asarray(mask, bool).reshape(right.shape)
    return float(np.mean(right[chosen])) if chosen.any() else float("nan")


def split_by_demo(entries: list[dict[str, Any]], cfg: GraspTrainConfig, salt: int) -> np.ndarray:
    """Boolean (N,) held-out mask: a val_fraction of the demonstrations, whole."""
    groups = [(e.get("demo"), e.get("config_id")) if "demo" in e else ("id", e["id"]) for e in entries]
    unique = sorted(set(groups), key=str)
    order = np.random.default_rng([cfg.seed, salt]).permutation(len(unique))
    held = {unique[i] for i in order[: max(1, round(cfg.val_fraction * len(unique)))]}
    return np.array([g in held for g in groups])


def _fit(
    kind: str,
    samples: list[tuple[np.ndarray, ...]],
    labels: np.ndarray,
    val: np.ndarray,
    cfg: GraspTrainConfig,
    salt: int,
    axes: tuple[str, ...],
    offsets_mm: np.ndarray,
    on_epoch: Callable[[], None] = lambda: None,
) -> tuple[TorchEnsemble, dict[str, Any]]:
    train, held = np.nonzero(~val)[0], np.nonzero(val)[0]
    inputs = [_uint8_tensor([samples[i][c] for i in train]) for c in range(len(samples[0]))]
    held_inputs = (
        [_uint8_tensor([samples[i][c] for i in held]) for c in range(len(samples[0]))] if len(held) else []
    )
    t0 = time.time()
    trained = [
        train_member(
            kind,
            inputs,
            labels[train],
            cfg,
            cfg.seed * 100 + salt * 10 + m,
            axes,
            (held_inputs, labels[held]),
            on_epoch,
        )
        for m in range(cfg.members)
    ]
    ensemble = TorchEnsemble([net for net, _ in trained])
    held_crops = [samples[i] for i in held]
    far = np.abs(offsets_mm[held]) >= FAR_OFFSET_MM  # nan (offset unknown) is not far
    stats = {
        "kind": kind,
        "train_samples": len(train),
        "val_samples": len(held),
        "val_accuracy": round(accuracy(ensemble, held_crops, labels[held]), 4),
        FAR_ACCURACY_KEY: _rounded(accuracy(ensemble, held_crops, labels[held], far)),
        "train_seconds": round(time.time() - t0, 1),
        "learning_curves": [curve for _, curve in trained],
    }
    return ensemble, stats


def _rounded(value: float) -> float | None:
    return None if not np.isfinite(value) else round(value, 4)


def train_grasp(
    data: Path,
    out_dir: Path,
    cfg: GraspTrainConfig,
    progress: bool = True,
    on_epoch: Callable[[int, int], None] | None = None,
) -> dict[str, dict]:
    """Train and write out_dir/grasp_{arm}_{x,y}.pt (and grasp_{arm}_xy.pt for Shared), each with
    a .json manifest and its ONNX export (.onnx, with .onnx.json), for both arms (`cfg.only`:
    those). `on_epoch(done, total)` after each member's epoch, over every ensemble trained (it may
    raise, `Stopped` say, to end the training: what was written stays)."""
    torch.set_num_threads(cfg.threads)
    dataset = DemoDataset(data)
    jobs = ensemble_jobs(cfg.shared)
    loaders: dict[
        str, Callable[[str], tuple[list[dict], list[tuple[np.ndarray, ...]], np.ndarray, np.ndarray]]
    ] = {
        "x": lambda arm: _axis_samples(dataset, arm, "x"),
        "y": lambda arm: _axis_samples(dataset, arm, "y"),
        "xy": lambda arm: _pair_samples(dataset, arm),
    }
    manifests: dict[str, dict] = {}
    todo = [(j, job) for j, job in enumerate(jobs) if not cfg.only or f"{job[0]}_{job[1]}" in cfg.only]
    total, done = len(todo) * cfg.members * cfg.epochs, 0

    def tick() -> None:
        nonlocal done
        done += 1
        if on_epoch is not None:
            on_epoch(done, total)

    for j, (arm, axis) in tqdm(todo, desc="train grasp", disable=not progress, unit="ensemble"):
        entries, samples, labels, offsets_mm = loaders[axis](arm)
        if len(samples) < 10:
            raise ConfigError(
                f"only {len(samples)} demonstrations for {arm} {axis} in {data}; run `houston collect`"
            )
        ensemble, stats = _fit(
            "shared" if axis == "xy" else "axis",
            samples,
            labels,
            split_by_demo(entries, cfg, j),
            cfg,
            j,
            AXES if axis == "xy" else (axis,),
            offsets_mm,
            tick,
        )
        manifest = {
            "arm": arm,
            "axis": axis,
            "config": asdict(cfg),
            **stats,
            "data": str(data),
            "data_made_by": json.loads(made_by.read_text())
            if (made_by := Path(data) / COLLECT_MANIFEST).exists()
            else None,
            "command": f"houston train grasp --data {data} --out {out_dir}"
            + (f" --only {' '.join(cfg.only)}" if cfg.only else "")
            + (f" --grasp-epochs {cfg.epochs}" if cfg.epochs != GraspTrainConfig.epochs else ""),
            "machine": f"{platform.machine()}, torch {torch.__version__}, {cfg.threads} CPU threads",
        }
        ensemble.save(policy_path(Path(out_dir), arm, axis), manifest)
        export_ensemble(policy_path(Path(out_dir), arm, axis))
        manifests[f"{arm}_{axis}"] = manifest
    return manifests


def _offset_mm(entry: dict[str, Any]) -> float:
    """The demonstration's offset (mm) along its axis; nan for a label without one (an operator's)."""
    value = entry.get("offset_mm")
    return float(value) if isinstance(value, int | float) else float("nan")


def _axis_samples(dataset: DemoDataset, arm: str, axis: str) -> Samples:
    entries = [e for e in dataset.entries() if e["arm"] == arm and e["axis"] == axis]
    samples: list[tuple[np.ndarray, ...]] = [(dataset.read_crop(e),) for e in entries]
    labels = np.array([[int(e["label"])] for e in entries]).reshape(-1, 1)
    return entries, samples, labels, np.array([[_offset_mm(e)] for e in entries]).reshape(-1, 1)


def _pair_samples(dataset: DemoDataset, arm: str) -> Samples:
    pairs = dataset.pairs(arm)
    samples: list[tuple[np.ndarray, ...]] = [(dataset.read_crop(x), dataset.read_crop(y)) for x, y in pairs]
    labels = np.array([[int(x["label"]), int(y["label"])] for x, y in pairs]).reshape(-1, 2)
    offsets = np.array([[_offset_mm(x), _offset_mm(y)] for x, y in pairs]).reshape(-1, 2)
    return [x for x, _ in pairs], samples, labels, offsets
