"""`houston train segmentation`: pre-train on floating needles, fine-tune on in-gripper ones.

Writes a checkpoint after every epoch, then the final weights and a JSON manifest beside them
saying how they were made (data, epochs, seed, held-out IoU), and their ONNX export for the
runtime (`houston.perception.onnx_export`). `no_sim=True` is the paper's
No-Sim-Data ablation: the in-gripper set alone, for as many steps as pre-training plus
fine-tuning take (a lab's labels alone, with no floating set beside them: the fine-tuning epochs).
From a checkpoint (`--from W.pt`) it fine-tunes only, as the paper fine-tuned on its 200
labelled images of the needle in the gripper.
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from houston.core.provenance import source_commit
from houston.core.segmentation_data import EMPTY_SET, FLOATING_SET, IN_GRIPPER_SET, is_bench_appearance
from houston.perception.augment import augment, resize_crop, unit_rgb, zoom
from houston.perception.dataset import Sample, load_dataset
from houston.perception.onnx_export import export_segmentation
from houston.perception.segnet import SIDE_MULTIPLE, WeightsInfo
from houston.perception.segnet_torch import (
    DEFAULT_WIDTHS,
    SegmentationNet,
    checkpoint_state,
    load_segnet,
    make_segnet,
    to_tensor,
)
from houston.perception.train_config import TrainConfig

# Share of crops taken around needle pixels (the rest anywhere: background, tools, clutter).
NEEDLE_CROP_FRACTION = 0.8


def _images(samples: list[Sample]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    rgb, masks = [], []
    for s in samples:
        rgb += [s.left, s.right]
        masks += [s.left_mask, s.right_mask]
    return rgb, masks


def _crop(
    rgb: np.ndarray, mask: np.ndarray, size: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A square crop of side `size` (at most the image's), mostly around needle pixels, maybe
    mirrored."""
    h, w = mask.shape
    size = min(size, h - h % 4, w - w % 4)
    ys, xs = np.nonzero(mask)
    if len(ys) and rng.random() < NEEDLE_CROP_FRACTION:
        k = rng.integers(len(ys))
        cy, cx = (
            ys[k] + rng.integers(-size // 3, size // 3 + 1),
            xs[k] + rng.integers(-size // 3, size // 3 + 1),
        )
    else:
        cy, cx = rng.integers(h), rng.integers(w)
    y0 = int(np.clip(cy - size // 2, 0, h - size))
    x0 = int(np.clip(cx - size // 2, 0, w - size))
    img, m = rgb[y0 : y0 + size, x0 : x0 + size], mask[y0 : y0 + size, x0 : x0 + size]
    if rng.random() < 0.5:
        img, m = img[:, ::-1], m[:, ::-1]
    return img, m


def _sample(rgb, masks, cfg: TrainConfig, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """One augmented training crop (crop_px, crop_px, 3) float32 and its mask from a random image."""
    i = int(rng.integers(len(rgb)))
    side = max(4, round(cfg.crop_px / zoom(cfg.augment, rng)))
    img, m = _crop(rgb[i], masks[i], side, rng)
    if cfg.augment_camera:
        return augment(img, m, cfg.crop_px, cfg.augment, rng)
    return resize_crop(unit_rgb(img), m, cfg.crop_px)


def _batch(
    sets: list[tuple[list, list, float]], cfg: TrainConfig, rng: np.random.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """A batch drawn from image sets `(rgb, masks, share)`, each crop's set picked by share."""
    shares = np.array([share for _, _, share in sets], dtype=float)
    picks = rng.choice(len(sets), size=cfg.batch_size, p=shares / shares.sum())
    crops = [_sample(sets[k][0], sets[k][1], cfg, rng) for k in picks]
    x = torch.from_numpy(np.stack([c[0] for c in crops])).permute(0, 3, 1, 2).contiguous()
    y = torch.from_numpy(np.stack([c[1] for c in crops]).astype(np.float32)).unsqueeze(1)
    return x, y


def _loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    bce = nn.functional.binary_cross_entropy_with_logits(logits, target, pos_weight=torch.tensor(5.0))
    p = torch.sigmoid(logits)
    dice = 1 - (2 * (p * target).sum() + 1) / (p.sum() + target.sum() + 1)
    return bce + dice


def _predictions(net: SegmentationNet, samples: list[Sample], threshold: float):
    """(predicted mask, true mask) of every image of `samples` (both of each pair), both cut to
    multiples of SIDE_MULTIPLE."""
    net.eval()
    with torch.inference_mode():
        for rgb, mask in zip(*_images(samples), strict=True):
            h, w = mask.shape
            rows, cols = slice(0, h - h % SIDE_MULTIPLE), slice(0, w - w % SIDE_MULTIPLE)
            yield torch.sigmoid(net(to_tensor(rgb[rows, cols]))[0, 0]).numpy() > threshold, mask[rows, cols]


def iou(net: SegmentationNet, samples: list[Sample], threshold: float = 0.5) -> float:
    """Intersection over union of the needle masks over a set of samples (both images)."""
    inter = union = 0
    for pred, mask in _predictions(net, samples, threshold):
        inter += int((pred & mask).sum())
        union += int((pred | mask).sum())
    return inter / max(union, 1)


def images_with_needle(net: SegmentationNet, samples: list[Sample], threshold: float = 0.5) -> int:
    """How many images of `samples` (both of each pair) have any pixel above `threshold`: on a
    set without needles, each is a ghost in the making."""
    return sum(bool(pred.any()) for pred, _ in _predictions(net, samples, threshold))


def _split(samples: list[Sample], fraction: float, seed: int) -> tuple[list[Sample], list[Sample]]:
    order = np.random.default_rng(seed).permutation(len(samples))
    n_val = max(1, round(fraction * len(samples)))
    return [samples[i] for i in order[n_val:]], [samples[i] for i in order[:n_val]]


def _run_epochs(net, sets, epochs, steps, lr, cfg, rng, checkpoints: Path, tag: str, progress: bool) -> None:
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, max(1, epochs * steps))
    for epoch in range(epochs):
        net.train()
        bar = tqdm(range(steps), desc=f"{tag} epoch {epoch + 1}/{epochs}", disable=not progress, unit="batch")
        for _ in bar:
            x, y = _batch(sets, cfg, rng)
            loss = _loss(net(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            bar.set_postfix(loss=f"{loss.item():.3f}")
        torch.save(checkpoint_state(net), checkpoints / f"{tag}_epoch{epoch + 1:02d}.pt")


def _command(data: Path, out: Path, cfg: TrainConfig, start: Path | None = None) -> str:
    """The `houston train segmentation` command line that trains with `cfg` (from `start`)."""
    words = [f"houston train segmentation --data {data} --out {out}"]
    if start is not None:
        words.append(f"--from {start}")
    words.append(f"--pretrain-epochs {cfg.pretrain_epochs} --finetune-epochs {cfg.finetune_epochs}")
    words.append(f"--seed {cfg.seed} --threads {cfg.threads} --crop-px {cfg.crop_px} --arch {cfg.arch}")
    words.append(f"--empty-share {cfg.empty_share}")
    if cfg.no_sim:
        words.append("--no-sim")
    else:
        words.append(f"--floating-share {cfg.finetune_floating_share}")
    if not cfg.augment_camera:
        words.append("--no-augment")
    return " ".join(words)


def train_segmentation(
    data: Path, out: Path, cfg: TrainConfig, progress: bool = True, start: Path | None = None
) -> dict:
    """Train and write `out` (.pt) with its manifest (.json) and its ONNX export (.onnx, with
    .onnx.json) beside it; returns the manifest. With `start` (a checkpoint), fine-tune it only:
    no pre-training, `cfg.finetune_epochs` on the in-gripper set of `data` (a lab's labelled
    images: `houston label masks`), the floating and empty sets mixed in only where `data` has
    them; the manifest gives the held-out IoU before and after."""
    if start is not None:
        return _fine_tune(data, out, cfg, start, progress)
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)

    def looks(samples: list[Sample]) -> list[Sample]:
        if cfg.no_sim:  # the paper's real images alone: the bench's look, no randomised ones
            return [s for s in samples if is_bench_appearance(s.entry)]
        return samples

    in_gripper = looks(load_dataset(Path(data) / IN_GRIPPER_SET))
    gripper_train, gripper_val = _split(in_gripper, cfg.val_fraction, cfg.seed)
    empty_dir = Path(data) / EMPTY_SET  # data folders made before the empty set have none
    empty = looks(load_dataset(empty_dir)) if empty_dir.is_dir() else []
    empty_train, empty_val = _split(empty, cfg.val_fraction, cfg.seed) if empty else ([], [])
    e_rgb, e_masks = _images(empty_train)
    empty_share = cfg.empty_share if empty_train else 0.0
    checkpoints = Path(out).with_suffix("").parent / (Path(out).stem + "_checkpoints")
    checkpoints.mkdir(parents=True, exist_ok=True)
    net = make_segnet(cfg.arch, cfg.width or DEFAULT_WIDTHS[cfg.arch])
    g_rgb, g_masks = _images(gripper_train)
    steps_finetune = max(1, len(g_rgb) // cfg.batch_size)
    t0 = time.time()
    manifest: dict = {
        "config": asdict(cfg),
        "in_gripper_train": len(gripper_train),
        "in_gripper_val": len(gripper_val),
        "empty_train": len(empty_train),
        "empty_val": len(empty_val),
    }
    if cfg.no_sim:
        floating_steps = 0
        if cfg.pretrain_epochs and (Path(data) / FLOATING_SET).is_dir():
            n_floating = len(load_dataset(Path(data) / FLOATING_SET))
            floating_steps = cfg.pretrain_epochs * max(1, 2 * n_floating // cfg.batch_size)
        epochs = (
            cfg.finetune_epochs + max(1, floating_steps // steps_finetune)
            if floating_steps
            else cfg.finetune_epochs
        )
        _run_epochs(
            net,
            [(g_rgb, g_masks, 1.0 - empty_share), (e_rgb, e_masks, empty_share)],
            epochs,
            steps_finetune,
            cfg.pretrain_lr,
            cfg,
            rng,
            checkpoints,
            "nosim",
            progress,
        )
        manifest["floating_train"] = 0
    else:
        floating_train, floating_val = _split(
            load_dataset(Path(data) / FLOATING_SET), cfg.val_fraction, cfg.seed
        )
        f_rgb, f_masks = _images(floating_train)
        steps = max(1, len(f_rgb) // cfg.batch_size)
        _run_epochs(
            net,
            [(f_rgb, f_masks, 1.0 - empty_share), (e_rgb, e_masks, empty_share)],
            cfg.pretrain_epochs,
            steps,
            cfg.pretrain_lr,
            cfg,
            rng,
            checkpoints,
            "pretrain",
            progress,
        )
        manifest["floating_train"] = len(floating_train)
        manifest["iou_floating_val_after_pretrain"] = round(iou(net, floating_val), 4)
        _run_epochs(
            net,
            _finetune_sets(
                (g_rgb, g_masks), (f_rgb, f_masks), (e_rgb, e_masks), empty_share, cfg.finetune_floating_share
            ),
            cfg.finetune_epochs,
            steps_finetune,
            cfg.finetune_lr,
            cfg,
            rng,
            checkpoints,
            "finetune",
            progress,
        )
        manifest["iou_floating_val"] = round(iou(net, floating_val), 4)
    manifest["iou_in_gripper_val"] = round(iou(net, gripper_val), 4)
    if empty_val:
        manifest["empty_val_images_with_needle"] = images_with_needle(net, empty_val)
    return _write(net, data, out, cfg, manifest, t0)


Images = tuple[list[np.ndarray], list[np.ndarray]]


def _finetune_sets(
    gripper: Images, floating: Images, empty: Images, empty_share: float, floating_share: float
) -> list[tuple[list[np.ndarray], list[np.ndarray], float]]:
    """The fine-tuning mix: (rgb, masks, share) of the in-gripper, floating and empty sets."""
    rest = 1.0 - empty_share
    return [
        (*gripper, rest * (1.0 - floating_share)),
        (*floating, rest * floating_share),
        (*empty, empty_share),
    ]


def _optional_set(data: Path, name: str, cfg: TrainConfig) -> tuple[list[Sample], list[Sample]]:
    """The (train, held-out) split of set `name` of `data`, empty where the folder is absent."""
    folder = Path(data) / name
    return _split(load_dataset(folder), cfg.val_fraction, cfg.seed) if folder.is_dir() else ([], [])


def _fine_tune(data: Path, out: Path, cfg: TrainConfig, start: Path, progress: bool) -> dict:
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    net = load_segnet(start)
    gripper_train, gripper_val = _split(load_dataset(Path(data) / IN_GRIPPER_SET), cfg.val_fraction, cfg.seed)
    floating_train, _ = _optional_set(data, FLOATING_SET, cfg)
    empty_train, empty_val = _optional_set(data, EMPTY_SET, cfg)
    g_rgb, g_masks = _images(gripper_train)
    f_rgb, f_masks = _images(floating_train)
    e_rgb, e_masks = _images(empty_train)
    empty_share = cfg.empty_share if empty_train else 0.0
    floating_share = cfg.finetune_floating_share if floating_train else 0.0
    checkpoints = Path(out).with_suffix("").parent / (Path(out).stem + "_checkpoints")
    checkpoints.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    manifest: dict = {
        "config": asdict(cfg),
        "from": str(start),
        "from_made_by": WeightsInfo.read(Path(start)).manifest.get("command"),
        "in_gripper_train": len(gripper_train),
        "in_gripper_val": len(gripper_val),
        "floating_train": len(floating_train),
        "empty_train": len(empty_train),
        "empty_val": len(empty_val),
        "iou_in_gripper_val_before": round(iou(net, gripper_val), 4),
    }
    _run_epochs(
        net,
        _finetune_sets((g_rgb, g_masks), (f_rgb, f_masks), (e_rgb, e_masks), empty_share, floating_share),
        cfg.finetune_epochs,
        max(1, len(g_rgb) // cfg.batch_size),
        cfg.finetune_lr,
        cfg,
        rng,
        checkpoints,
        "finetune",
        progress,
    )
    manifest["iou_in_gripper_val"] = round(iou(net, gripper_val), 4)
    if empty_val:
        manifest["empty_val_images_with_needle"] = images_with_needle(net, empty_val)
    return _write(net, data, out, cfg, manifest, t0, start)


def _write(
    net: SegmentationNet,
    data: Path,
    out: Path,
    cfg: TrainConfig,
    manifest: dict,
    t0: float,
    start: Path | None = None,
) -> dict:
    """Write the weights, their manifest (how they were made, completed here) and their export."""
    manifest.update(
        train_seconds=round(time.time() - t0, 1),
        machine=f"{platform.machine()}, torch {torch.__version__}, {cfg.threads} CPU threads",
        git_commit=source_commit(),
        data=str(data),
        data_made_by=json.loads(made_by.read_text())
        if (made_by := Path(data) / "datagen.json").exists()
        else None,
        command=_command(data, out, cfg, start),
        parameters=sum(p.numel() for p in net.parameters()),
    )
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    torch.save(checkpoint_state(net), out)
    Path(out).with_suffix(".json").write_text(json.dumps(manifest, indent=2) + "\n")
    export_segmentation(Path(out))
    return manifest
