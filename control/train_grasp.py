"""`houston train grasp`: voting ensembles of five classifiers per arm and axis, and the Shared
(x,y) baseline (one network on both crops) per arm.

Each member trains on its own bootstrap sample of the demonstrations (of one folder or several);
each ensemble is written as a checkpoint (.pt) and its ONNX export (.onnx) for the runtime. The
held-out split is by demonstration (whole scenes), so the accuracy written to the manifest is on
scenes the ensemble never saw. Given a starting folder of ensembles (`--from`), each member starts
from one of that folder's and is fine-tuned; the starting ensemble's accuracy on the same held-out
split is written beside the result's ("before").
"""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from houston.control.crops import AXES
from houston.control.demos import COLLECT_MANIFEST, FAR_OFFSET_MM, DemoDataset
from houston.control.grasp_export import export_ensemble
from houston.control.grasp_net import copy_ensemble, policy_path
from houston.control.grasp_net_torch import NETS, GraspNet, SharedGraspNet, TorchEnsemble
from houston.control.grasp_train_config import GraspTrainConfig, check_enough_samples, ensemble_jobs
from houston.core.errors import ConfigError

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
    init: GraspNet | SharedGraspNet | None = None,
) -> tuple[GraspNet | SharedGraspNet, list[dict[str, float]]]:
    """One network of `kind` on a bootstrap sample: inputs are (N, 3, H, W) uint8 per crop,
    labels (N, outputs) of +1/-1, `axes` the axis of each crop; with its learning curve, one entry
    per epoch: the mean training loss and, given `held_out` (inputs, labels), this network's
    accuracy on them. `on_epoch()` after each epoch (it may raise to stop the training). Given
    `init` (a network of the same kind and crop sizes), it begins from a copy of its weights."""
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed)
    net = NETS[kind](cfg.width, *((x.shape[2], x.shape[3]) for x in inputs))
    if init is not None:
        if init.kind != kind or init.crop_hw != net.crop_hw or init.width != net.width:
            raise ConfigError(
                f"--from: a {init.kind} network of width {init.width} on crops {init.crop_hw}"
                f" cannot start a {kind} one of width {net.width} on {net.crop_hw}"
            )
        net.load_state_dict(init.state_dict())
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
    groups = [
        ((e.get("demo"), e.get("config_id")) if "demo" in e else ("id", e["id"]))
        + ((e["folder"],) if "folder" in e else ())
        for e in entries
    ]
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
    start: TorchEnsemble | None = None,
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
            None if start is None else start.nets[m % len(start.nets)],
        )
        for m in range(cfg.members)
    ]
    ensemble = TorchEnsemble([net for net, _ in trained])
    held_crops = [samples[i] for i in held]
    far = np.abs(offsets_mm[held]) >= FAR_OFFSET_MM  # nan (offset unknown) is not far
    before = (
        {}
        if start is None
        else {
            "val_accuracy_before": round(accuracy(start, held_crops, labels[held]), 4),
            f"{FAR_ACCURACY_KEY}_before": _rounded(accuracy(start, held_crops, labels[held], far)),
        }
    )
    stats = {
        "kind": kind,
        "train_samples": len(train),
        "val_samples": len(held),
        "val_accuracy": round(accuracy(ensemble, held_crops, labels[held]), 4),
        FAR_ACCURACY_KEY: _rounded(accuracy(ensemble, held_crops, labels[held], far)),
        **before,
        "train_seconds": round(time.time() - t0, 1),
        "learning_curves": [curve for _, curve in trained],
    }
    return ensemble, stats


def _rounded(value: float) -> float | None:
    return None if not np.isfinite(value) else round(value, 4)


def train_grasp(
    data: Path | Sequence[Path],
    out_dir: Path,
    cfg: GraspTrainConfig,
    progress: bool = True,
    on_epoch: Callable[[int, int], None] | None = None,
    start: Path | None = None,
) -> dict[str, dict]:
    """Train and write out_dir/grasp_{arm}_{x,y}.pt (and grasp_{arm}_xy.pt for Shared), each with
    a .json manifest and its ONNX export (.onnx, with .onnx.json), for both arms (`cfg.only`:
    those), on the demonstrations of `data` (one folder or several, pooled). `start`: a folder of
    ensembles (`houston train grasp --out`, or the shipped control/weights/) to fine-tune instead
    of training anew. `on_epoch(done, total)` after each member's epoch, over every ensemble
    trained (it may raise, `Stopped` say, to end the training: what was written stays)."""
    torch.set_num_threads(cfg.threads)
    folders = [Path(data)] if isinstance(data, str | Path) else [Path(d) for d in data]
    if not folders:
        raise ConfigError("train grasp: no demonstration folder given")
    datasets = [DemoDataset(folder) for folder in folders]
    jobs = ensemble_jobs(cfg.shared)
    loaders: dict[str, Callable[[DemoDataset, str], Samples]] = {
        "x": lambda dataset, arm: _axis_samples(dataset, arm, "x"),
        "y": lambda dataset, arm: _axis_samples(dataset, arm, "y"),
        "xy": _pair_samples,
    }
    manifests: dict[str, dict] = {}
    todo = [(j, job) for j, job in enumerate(jobs) if not cfg.only or f"{job[0]}_{job[1]}" in cfg.only]
    total, done = len(todo) * cfg.members * cfg.epochs, 0

    def tick() -> None:
        nonlocal done
        done += 1
        if on_epoch is not None:
            on_epoch(done, total)

    starts = {(arm, axis): _start_ensemble(start, arm, axis) for _, (arm, axis) in todo if start is not None}
    data_text = " ".join(str(f) for f in folders)
    check_enough_samples(datasets, [job for _, job in todo], data_text)
    if start is not None:  # OUT a whole set: what is not trained here comes as it was
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        for arm, axis in jobs:
            if (arm, axis) not in starts and not policy_path(Path(out_dir), arm, axis).exists():
                copy_ensemble(start, Path(out_dir), arm, axis)
    for j, (arm, axis) in tqdm(todo, desc="train grasp", disable=not progress, unit="ensemble"):
        entries, samples, labels, offsets_mm = _pooled([loaders[axis](d, arm) for d in datasets])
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
            starts.get((arm, axis)),
        )
        manifest = {
            "arm": arm,
            "axis": axis,
            "config": asdict(cfg),
            **stats,
            "data": data_text,
            "data_made_by": _made_by(folders[0]) if len(folders) == 1 else [_made_by(f) for f in folders],
            **(
                {}
                if start is None
                else {"from": str(start), "from_made_by": _start_command(start, arm, axis)}
            ),
            "command": f"houston train grasp --data {data_text} --out {out_dir}"
            + ("" if start is None else f" --from {start}")
            + (f" --only {' '.join(cfg.only)}" if cfg.only else "")
            + (f" --grasp-epochs {cfg.epochs}" if cfg.epochs != GraspTrainConfig.epochs else ""),
            "machine": f"{platform.machine()}, torch {torch.__version__}, {cfg.threads} CPU threads",
        }
        ensemble.save(policy_path(Path(out_dir), arm, axis), manifest)
        export_ensemble(policy_path(Path(out_dir), arm, axis))
        manifests[f"{arm}_{axis}"] = manifest
    return manifests


def _made_by(folder: Path) -> dict[str, Any] | None:
    """The `houston collect` manifest of a demonstration folder, if it has one."""
    path = folder / COLLECT_MANIFEST
    return json.loads(path.read_text()) if path.exists() else None


def _start_ensemble(start: Path, arm: str, axis: str) -> TorchEnsemble:
    path = policy_path(start, arm, axis)
    if not path.is_file():
        raise ConfigError(f"--from {start} has no {path.name} to fine-tune")
    return TorchEnsemble.load(path)


def _start_command(start: Path, arm: str, axis: str) -> str | None:
    """The command that trained the ensemble a fine-tuning started from, if its manifest says."""
    path = policy_path(start, arm, axis).with_suffix(".json")
    return json.loads(path.read_text()).get("command") if path.is_file() else None


def _pooled(parts: list[Samples]) -> Samples:
    """Samples of several folders as one; with more than one, each entry copied with its folder's
    index (`folder`), so that the held-out split keeps demonstrations of different folders apart."""
    if len(parts) == 1:
        return parts[0]
    entries = [dict(e, folder=f) for f, part in enumerate(parts) for e in part[0]]
    crops = [c for part in parts for c in part[1]]
    outputs = parts[0][2].shape[1]
    labels = np.concatenate([part[2].reshape(-1, outputs) for part in parts])
    offsets = np.concatenate([part[3].reshape(-1, outputs) for part in parts])
    return entries, crops, labels, offsets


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
