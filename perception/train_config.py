"""What `houston train segmentation` is asked for: epochs, crop size, seed, threads, the
No-Sim-Data ablation, the floating share and the camera effects (`TrainConfig`), checked where it
is made; the CLI takes it as it is (its options are these fields, their help lines these
docstrings), so a default, a range and its help are written once. No torch here: the CLI reads
this before it imports torch."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Annotated, Literal

import tyro

from houston.core.errors import ConfigError
from houston.perception.augment import AugmentConfig
from houston.perception.onnx_session import check_threads

__all__ = ["MAX_CROP_PX", "MIN_CROP_PX", "TrainConfig"]

MIN_CROP_PX = 32
MAX_CROP_PX = 512


@dataclass(frozen=True)
class TrainConfig:
    """How the segmentation network is trained: epochs of pre-training on floating needles and of
    fine-tuning on in-gripper ones, batch, crop side (px), learning rates, held-out fraction, the
    network's architecture and width (none: the architecture's own), seed, threads, the share of
    crops from the empty set; the camera effects drawn on every crop (`augment`, off with
    `augment_camera=False`) and the share (0..1) of fine-tuning crops still drawn from the floating
    set, which keeps what pre-training learnt of other appearances."""

    pretrain_epochs: int = 4
    """epochs on the floating set, >= 0"""
    finetune_epochs: int = 20
    """epochs on the in-gripper set, >= 0"""
    seed: int = 0
    """random seed, an integer >= 0"""
    no_sim: bool = False
    """the No-Sim-Data ablation: bench-appearance in-gripper needles only, for as many steps"""
    finetune_floating_share: Annotated[float, tyro.conf.arg(name="floating-share")] = 0.5
    """share of fine-tuning crops from the floating set, 0 <= share < 1"""
    augment_camera: Annotated[bool, tyro.conf.arg(name="augment")] = True
    """draw camera effects (zoom, colour, blur, noise, JPEG) on the crops"""
    threads: int = 2
    """CPU threads for torch, 1..64"""
    crop_px: int = 128
    """side of the square training crops in px, a multiple of 4 within 32..512"""
    arch: Literal["unet", "patch"] = "unet"
    """the network: unet (the segmenter, 7.1 k multiply-adds a pixel) or patch (the detector, 456)"""
    empty_share: float = 0.15
    """share of crops from the empty set (bench scenes, no needle), 0 <= share < 0.5; 0 without that set"""
    batch_size: tyro.conf.Suppress[int] = 16
    pretrain_lr: tyro.conf.Suppress[float] = 3e-3
    finetune_lr: tyro.conf.Suppress[float] = 1e-3
    val_fraction: tyro.conf.Suppress[float] = 0.1
    width: tyro.conf.Suppress[int | None] = None
    augment: tyro.conf.Suppress[AugmentConfig] = field(default_factory=AugmentConfig)

    def __post_init__(self) -> None:
        for option, value in (
            ("pretrain-epochs", self.pretrain_epochs),
            ("finetune-epochs", self.finetune_epochs),
        ):
            if value < 0:
                raise ConfigError(f"--{option} must be >= 0, got {value}")
        if self.seed < 0:
            raise ConfigError(f"--seed must be >= 0, got {self.seed}")
        check_threads(self.threads)
        if not 0.0 <= self.finetune_floating_share < 1.0:
            raise ConfigError(f"--floating-share must be within [0, 1), got {self.finetune_floating_share}")
        if self.crop_px % 4 or not MIN_CROP_PX <= self.crop_px <= MAX_CROP_PX:
            raise ConfigError(
                f"--crop-px must be a multiple of 4 within {MIN_CROP_PX}..{MAX_CROP_PX}, got {self.crop_px}"
            )
        if not 0.0 <= self.empty_share < 0.5:
            raise ConfigError(f"--empty-share must be within [0, 0.5), got {self.empty_share}")
        if self.width is not None and not 1 <= self.width <= 256:
            raise ConfigError(f"train: width must be within 1..256, got {self.width}")
        if self.batch_size < 1:
            raise ConfigError(f"train: batch_size must be >= 1, got {self.batch_size}")
        if not 0 < self.val_fraction < 0.5:
            raise ConfigError(f"train: val_fraction must be in (0, 0.5), got {self.val_fraction}")
