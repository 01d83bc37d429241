"""Segmentation speed (`houston bench perception --speed`): each backend and variant on a window
pair, a 1280x720 pair and a 2208x1242 pair, idle and beside a CPU hog the bench starts and
stops itself, against issue 18's targets.

Variants run interleaved (every repeat times each variant once per size, in turn), so a load
that changes during the run (the machine is shared) falls on all of them alike. Masks are
compared with the reference (onnxruntime fp32, one thread): a variant whose masks agree less
than `AGREEMENT_MIN` (IoU) does not count for the targets. torch and OpenVINO are optional: a
row is left out, with a note, when its package is not importable.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from houston.core.errors import ConfigError
from houston.core.transforms import inv_T
from houston.core.windows import GRIPPER_WINDOW_PX, stereo_windows
from houston.perception.coarse_fine import DETECTOR_CONFIG, CoarseFineConfig, CoarseFineSegmenter
from houston.perception.onnx_session import CHECKPOINT_SUFFIX, check_threads, onnx_path
from houston.perception.segnet import (
    DEFAULT_THRESHOLD,
    DETECTOR_WEIGHTS,
    Segmenter,
    padded_batch,
    shipped_weights,
)
from houston.server.bench.cpu_load import cpu_hogs
from houston.sim.arm import sim_arm
from houston.sim.world import SimWorld

__all__ = [
    "AGREEMENT_MIN",
    "BESIDE_HOG",
    "CALIBRATION_DOWNSCALE",
    "HD_PAIR",
    "HD_SIZE",
    "HOG_SLOWDOWN",
    "IDLE",
    "MAX_REPEATS",
    "REFERENCE",
    "TARGETS_MS",
    "TORCH_THREADS",
    "TWO_K_PAIR",
    "TWO_K_SIZE",
    "WINDOW_PAIR",
    "PairSegmenter",
    "Pairs",
    "SpeedConfig",
    "SpeedResult",
    "bench_segmentation_speed",
    "openvino_variant",
    "rendered_pairs",
    "run_speed_bench",
    "speed_pairs",
    "speed_variants",
    "time_variants",
    "torch_variant",
]

PairSegmenter = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
Pairs = dict[str, tuple[np.ndarray, np.ndarray]]

WINDOW_PAIR = "window pair"
HD_PAIR = "1280x720 pair"
TWO_K_PAIR = "2208x1242 pair"
HD_SIZE = (1280, 720)
TWO_K_SIZE = (2208, 1242)
IDLE = "idle"
BESIDE_HOG = "beside a CPU hog"
# Issue 18's targets (ms per pair, on the machine's 2 cores) and the slow-down allowed beside a
# second CPU-bound job.
TARGETS_MS = {WINDOW_PAIR: 10.0, HD_PAIR: 33.0}
HOG_SLOWDOWN = 2.0
# Masks agreeing less than this with the reference's (IoU) do not count for a target.
AGREEMENT_MIN = 0.95
REFERENCE = "onnxruntime fp32, 1 thread"
# A busy loop on one core that ends itself once the bench that started it is gone.
# torch's threads: beside other jobs a second one makes a window pair 350 ms (84-126 ms on one).
TORCH_THREADS = 1
# The bench's process id is its argument.
MAX_REPEATS = 1000
# Full frames calibrate int8 at 1/4 size: the calibrator keeps every intermediate tensor of
# every image (GBs for a 1280x720 frame).
CALIBRATION_DOWNSCALE = 4


@dataclass(frozen=True)
class SpeedConfig:
    """`repeats` (1..1000): timings per variant, size and condition (the median is reported);
    `hog`: also time beside a CPU hog; `threads` (1..64): intra-op threads of every variant but
    the one-thread reference and torch; `coarse_fine`: the coarse-to-fine variant's settings
    (by default windows too go through the coarse pass, to time it there)."""

    repeats: int = 3
    hog: bool = True
    threads: int = 2
    coarse_fine: CoarseFineConfig = field(default_factory=lambda: CoarseFineConfig(min_pixels=0))

    def __post_init__(self) -> None:
        if not 1 <= self.repeats <= MAX_REPEATS:
            raise ConfigError(f"speed repeats must be within 1..{MAX_REPEATS}, got {self.repeats}")
        check_threads(self.threads, "speed threads")


@dataclass(frozen=True)
class SpeedResult:
    """Median ms per variant, size and condition (`ms[variant][size][condition]`), each
    variant's mask IoU with the reference per size (`agreement[variant][size]`), the notes
    (rows left out and why), the load average (1, 5, 15 min) before and after, the repeats."""

    ms: dict[str, dict[str, dict[str, float]]]
    agreement: dict[str, dict[str, float]]
    notes: tuple[str, ...]
    load_before: tuple[float, float, float]
    load_after: tuple[float, float, float]
    repeats: int
    sizes: tuple[str, ...]
    conditions: tuple[str, ...]

    def best(self, size: str, condition: str) -> tuple[str, float] | None:
        """The fastest variant on `size` under `condition` whose masks agree with the
        reference's (IoU >= AGREEMENT_MIN), and its ms; None if none does."""
        timed = [
            (by_size[size][condition], name)
            for name, by_size in self.ms.items()
            if self.agreement[name].get(size, 0.0) >= AGREEMENT_MIN
        ]
        return (min(timed)[1], min(timed)[0]) if timed else None

    def target_lines(self) -> list[str]:
        """One line per target and condition: met or missed, by the fastest agreeing variant."""
        out = []
        for size, target in TARGETS_MS.items():
            if size not in self.sizes:
                continue
            for condition in self.conditions:
                limit = target * (HOG_SLOWDOWN if condition == BESIDE_HOG else 1.0)
                best = self.best(size, condition)
                label = f"target {size} <= {limit:.0f} ms {condition}"
                if best is None:
                    out.append(f"{label}: missed (no variant's masks agree with the reference)")
                    continue
                name, ms = best
                verdict = "met" if ms <= limit else f"missed by {ms / limit:.1f}x"
                out.append(f"{label}: {verdict} (fastest: {name}, {ms:.1f} ms)")
        return out

    def lines(self) -> list[str]:
        """The timings table (ms, median of `repeats`; a row per variant and pair), the
        targets and the notes."""
        nw = max(len("variant"), *(len(n) for n in self.ms))
        sw = max(len("pair"), *(len(s) for s in self.sizes))
        cw = max(len(c) for c in self.conditions)
        load = lambda avg: ", ".join(f"{v:.2f}" for v in avg)  # noqa: E731
        out = [
            f"segmentation time per pair (ms, median of {self.repeats}; variants interleaved; load average"
            f" (1, 5, 15 min) before {load(self.load_before)}, after {load(self.load_after)})",
            f"{'variant':{nw}s} {'pair':{sw}s}"
            + "".join(f" {c:>{cw}s}" for c in self.conditions)
            + f" {'IoU with ref.':>13s}",
        ]
        for name, by_size in self.ms.items():
            for i, size in enumerate(self.sizes):
                out.append(
                    f"{name if i == 0 else '':{nw}s} {size:{sw}s}"
                    + "".join(f" {by_size[size][c]:>{cw}.1f}" for c in self.conditions)
                    + (
                        f" {self.agreement[name][size]:>13.3f}"
                        if size in self.agreement[name]
                        else f" {'-':>13s}"
                    )
                )
        return out + self.target_lines() + [f"note: {n}" for n in self.notes]


def rendered_pairs(
    world: SimWorld, config_id: int = 0, seed: int = 0, window: tuple[int, int] = GRIPPER_WINDOW_PX
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """A window pair (`window` (width, height) px around the giver's kinematic gripper, as the
    servo loops see it) and the full stereo pair of the bench after `world.reset(config_id,
    seed=seed)`; RGB (H, W, 3) uint8."""
    world.reset(config_id, seed=seed)
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    tool_left = (inv_T(left.T_world_camera) @ sim_arm(world, "PSM1").measured_cp())[:3, 3]
    roi_l, roi_r = stereo_windows(left.info, right.info, tool_left, *window)
    windows = (world.render("stereo_left", roi_l).rgb, world.render("stereo_right", roi_r).rgb)
    return windows, (world.render("stereo_left").rgb, world.render("stereo_right").rgb)


def speed_pairs(
    window_pair: tuple[np.ndarray, np.ndarray], full_pair: tuple[np.ndarray, np.ndarray]
) -> Pairs:
    """The pairs timed: a window pair, a full frame pair at 1280x720 and the same frames
    resized (bilinear) to 2208x1242 (a ZED 2K pair); RGB (H, W, 3) uint8."""
    return {
        WINDOW_PAIR: window_pair,
        HD_PAIR: (cv2.resize(full_pair[0], HD_SIZE), cv2.resize(full_pair[1], HD_SIZE)),
        TWO_K_PAIR: (cv2.resize(full_pair[0], TWO_K_SIZE), cv2.resize(full_pair[1], TWO_K_SIZE)),
    }


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    union = int((a | b).sum())
    return 1.0 if union == 0 else int((a & b).sum()) / union


def time_variants(
    variants: dict[str, PairSegmenter], pairs: Pairs, repeats: int
) -> dict[str, dict[str, float]]:
    """Median ms of each variant on each pair, `repeats` timings each, interleaved."""
    times: dict[str, dict[str, list[float]]] = {v: {s: [] for s in pairs} for v in variants}
    for _ in range(repeats):
        for size, (left, right) in pairs.items():
            for name, segment in variants.items():
                t0 = time.perf_counter()
                segment(left, right)
                times[name][size].append((time.perf_counter() - t0) * 1e3)
    return {v: {s: statistics.median(t) for s, t in by_size.items()} for v, by_size in times.items()}


def bench_segmentation_speed(
    variants: dict[str, PairSegmenter], pairs: Pairs, config: SpeedConfig, notes: tuple[str, ...] = ()
) -> SpeedResult:
    """Time every variant (the first is the reference of mask agreement) on every pair, idle
    and, with `config.hog`, beside a CPU hog; each variant runs each pair once untimed first."""
    reference = next(iter(variants.values()))
    agreement: dict[str, dict[str, float]] = {v: {} for v in variants}
    for size, (left, right) in pairs.items():
        ref = reference(left, right)
        for name, segment in variants.items():
            masks = segment(left, right)
            agreement[name][size] = (_iou(masks[0], ref[0]) + _iou(masks[1], ref[1])) / 2
    load_before = os.getloadavg()
    conditions = (IDLE, BESIDE_HOG) if config.hog else (IDLE,)
    by_condition = {IDLE: time_variants(variants, pairs, config.repeats)}
    if config.hog:
        with cpu_hogs(1):
            by_condition[BESIDE_HOG] = time_variants(variants, pairs, config.repeats)
    ms = {v: {s: {c: by_condition[c][v][s] for c in conditions} for s in pairs} for v in variants}
    return SpeedResult(
        ms, agreement, notes, load_before, os.getloadavg(), config.repeats, tuple(pairs), conditions
    )


def _masks(probs: np.ndarray, h: int, w: int) -> tuple[np.ndarray, np.ndarray]:
    masks = probs[:, 0, :h, :w] > DEFAULT_THRESHOLD
    return masks[0], masks[1]


def torch_variant(weights: Path, threads: int) -> PairSegmenter:
    """The torch network of checkpoint `weights` on `threads` threads (ImportError without torch)."""
    import torch

    from houston.perception.segnet_torch import batch_tensor, load_segnet

    net = load_segnet(weights)

    def segment(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        torch.set_num_threads(threads)
        with torch.inference_mode():
            logits = net(batch_tensor(padded_batch((left, right))))
        return _masks(torch.sigmoid(logits).numpy(), *left.shape[:2])

    return segment


def openvino_variant(model: Path, threads: int) -> PairSegmenter:
    """The ONNX model `model` on OpenVINO's CPU plugin, latency hint, `threads` threads
    (ImportError without openvino)."""
    import openvino as ov

    core = ov.Core()
    network = core.read_model(str(model))
    network.reshape({network.inputs[0].get_any_name(): ov.PartialShape([-1, -1, -1, 3])})
    compiled = core.compile_model(
        network, "CPU", {"INFERENCE_NUM_THREADS": threads, "PERFORMANCE_HINT": "LATENCY"}
    )
    request = compiled.create_infer_request()

    def segment(left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        probs = request.infer({0: padded_batch((left, right))})[0]
        return _masks(np.asarray(probs), *left.shape[:2])

    return segment


def speed_variants(
    weights: Path | None, config: SpeedConfig, calibration: list[np.ndarray], work_dir: Path
) -> tuple[dict[str, PairSegmenter], tuple[str, ...]]:
    """The variants timed (the reference first) on segmentation `weights` (.pt beside its
    export; none: the shipped ones) and the notes on those left out: onnxruntime fp32 on one
    thread and on `config.threads`, torch (one thread), onnxruntime int8 (calibrated on
    `calibration`, written into `work_dir`), OpenVINO fp32, coarse-to-fine on onnxruntime
    fp32, the shipped patch detector alone, and the detector ahead of the network in its boxes
    (on one thread and on `config.threads`)."""
    from houston.perception.quantize import quantize_segmentation

    checkpoint = Path(weights) if weights is not None else shipped_weights()
    model = onnx_path(checkpoint)
    n = config.threads
    threads = f"{n} thread{'s' if n > 1 else ''}"
    variants: dict[str, PairSegmenter] = {REFERENCE: Segmenter(model, threads=1).pair}
    if n != 1:
        variants[f"onnxruntime fp32, {threads}"] = Segmenter(model, threads=n).pair
    notes = []
    if checkpoint.suffix != CHECKPOINT_SUFFIX:
        notes.append(f"torch row left out: {checkpoint.name} is no torch checkpoint")
    else:
        try:
            variants["torch, 1 thread"] = torch_variant(checkpoint, TORCH_THREADS)
        except ImportError as exc:
            notes.append(f"torch row left out: {exc} (the train extra installs it)")
    try:
        int8 = quantize_segmentation(model, work_dir / "segnet_int8.onnx", calibration)
        variants[f"onnxruntime int8 (QDQ), {threads}"] = Segmenter(int8, threads=n).pair
    except ConfigError as exc:
        notes.append(f"int8 row left out: {exc}")
    try:
        variants[f"OpenVINO fp32, {threads}"] = openvino_variant(model, n)
    except ImportError as exc:
        notes.append(f"OpenVINO row left out: {exc} (pip install openvino)")
    cf = CoarseFineSegmenter(Segmenter(model, threads=n), config.coarse_fine)
    variants[f"coarse-to-fine x{config.coarse_fine.factor} (onnxruntime), {threads}"] = cf.pair
    detector = Segmenter(shipped_weights(DETECTOR_WEIGHTS), threads=1)
    variants["patch detector alone (onnxruntime), 1 thread"] = detector.pair
    for name, count in (("1 thread", 1), (threads, n)):
        found = CoarseFineSegmenter(Segmenter(model, threads=count), DETECTOR_CONFIG, detector)
        variants[f"patch detector, the network in its boxes, {name}"] = found.pair
    return variants, tuple(notes)


def run_speed_bench(
    window_pair: tuple[np.ndarray, np.ndarray],
    full_pair: tuple[np.ndarray, np.ndarray],
    weights: Path | None = None,
    config: SpeedConfig | None = None,
) -> SpeedResult:
    """The speed table on a rendered window pair and full 1280x720 pair (RGB (H, W, 3) uint8),
    calibrating int8 on the window pair and the full pair downscaled by `CALIBRATION_DOWNSCALE`."""
    config = config or SpeedConfig()
    small = [
        cv2.resize(
            im, None, fx=1 / CALIBRATION_DOWNSCALE, fy=1 / CALIBRATION_DOWNSCALE, interpolation=cv2.INTER_AREA
        )
        for im in full_pair
    ]
    with tempfile.TemporaryDirectory(prefix="houston-speed-") as tmp:
        variants, notes = speed_variants(weights, config, [*window_pair, *small], Path(tmp))
        return bench_segmentation_speed(variants, speed_pairs(window_pair, full_pair), config, notes)
