"""Camera effects drawn at random on training crops, so that the segmentation network learns
the needle rather than one renderer's and one camera's look.

Each effect is a pure function of an RGB crop and a generator; `augment` applies each with its
own probability, in the order a camera makes them: scale (another focal length or distance),
colour (white balance, hue, gamma, contrast), light falloff (vignetting), optics (defocus,
motion blur), sensor (shot and read noise) and compression (JPEG). The mask is warped with the
image where the geometry changes (scale) and is kept elsewhere: blur and noise do not move the
wire.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError

__all__ = [
    "AugmentConfig",
    "augment",
    "defocus",
    "jpeg",
    "motion_blur",
    "recolour",
    "resize_crop",
    "sensor_noise",
    "unit_rgb",
    "vignette",
    "zoom",
]

_UINT8_MAX = 255.0


@dataclass(frozen=True)
class AugmentConfig:
    """Ranges and probabilities (0..1) of the camera effects.

    `scale`: (min, max) zoom of a crop (0.25..4); `hue_deg`: max hue rotation (0..180);
    `channel_gain`: max per-channel gain deviation (0..1, white balance); `gamma`: (min, max)
    (0.2..5); `contrast`: max contrast deviation (0..1); `vignette`: max light falloff at the
    corners (0..1); `defocus_px`: max Gaussian sigma (px, 0..10); `motion_px`: max motion-blur
    length (px, 0..30); `noise`: max read-noise sigma (fraction of full scale, 0..0.5);
    `jpeg_quality`: (min, max) JPEG quality (1..100).
    """

    p_scale: float = 0.5
    scale: tuple[float, float] = (0.5, 1.5)
    p_colour: float = 0.9
    hue_deg: float = 180.0
    channel_gain: float = 0.3
    gamma: tuple[float, float] = (0.6, 1.6)
    contrast: float = 0.4
    p_grey: float = 0.05
    p_vignette: float = 0.3
    vignette: float = 0.5
    p_defocus: float = 0.4
    defocus_px: float = 1.5
    p_motion: float = 0.25
    motion_px: float = 6.0
    p_noise: float = 0.6
    noise: float = 0.05
    p_jpeg: float = 0.4
    jpeg_quality: tuple[int, int] = (35, 95)

    def __post_init__(self) -> None:
        for name in (
            "p_scale",
            "p_colour",
            "p_grey",
            "p_vignette",
            "p_defocus",
            "p_motion",
            "p_noise",
            "p_jpeg",
        ):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError(f"augment.{name}: a probability within 0..1, got {getattr(self, name)!r}")
        checks = (
            ("scale", 0.25 <= self.scale[0] <= self.scale[1] <= 4.0, "0.25 <= min <= max <= 4"),
            ("hue_deg", 0.0 <= self.hue_deg <= 180.0, "within 0..180"),
            ("channel_gain", 0.0 <= self.channel_gain <= 1.0, "within 0..1"),
            ("gamma", 0.2 <= self.gamma[0] <= self.gamma[1] <= 5.0, "0.2 <= min <= max <= 5"),
            ("contrast", 0.0 <= self.contrast <= 1.0, "within 0..1"),
            ("vignette", 0.0 <= self.vignette <= 1.0, "within 0..1"),
            ("defocus_px", 0.0 <= self.defocus_px <= 10.0, "within 0..10"),
            ("motion_px", 0.0 <= self.motion_px <= 30.0, "within 0..30"),
            ("noise", 0.0 <= self.noise <= 0.5, "within 0..0.5"),
            (
                "jpeg_quality",
                1 <= self.jpeg_quality[0] <= self.jpeg_quality[1] <= 100,
                "1 <= min <= max <= 100",
            ),
        )
        for name, ok, expected in checks:
            if not ok:
                raise ConfigError(f"augment.{name}: must be {expected}, got {getattr(self, name)!r}")


def unit_rgb(rgb: np.ndarray) -> np.ndarray:
    """uint8 RGB as float32 in [0, 1]."""
    return rgb.astype(np.float32) / np.float32(_UINT8_MAX)


def zoom(cfg: AugmentConfig, rng: np.random.Generator) -> float:
    """A crop's zoom factor: 1, or with probability `p_scale` one drawn log-uniformly from
    `scale` (above 1 the needle looks larger)."""
    if rng.random() >= cfg.p_scale:
        return 1.0
    return float(np.exp(rng.uniform(np.log(cfg.scale[0]), np.log(cfg.scale[1]))))


def resize_crop(rgb: np.ndarray, mask: np.ndarray, size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """A crop (H, W, 3) float32 and its mask (H, W) bool resized to (size, size): a pixel is
    needle where the resized mask covers half of it."""
    if rgb.shape[:2] == (size_px, size_px):
        return rgb, mask
    shrink = rgb.shape[0] > size_px
    interp = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    img = cv2.resize(rgb, (size_px, size_px), interpolation=interp)
    m = cv2.resize(mask.astype(np.float32), (size_px, size_px), interpolation=interp)
    return img, m >= 0.5


def recolour(rgb: np.ndarray, cfg: AugmentConfig, rng: np.random.Generator) -> np.ndarray:
    """Hue rotated (about the grey axis, which keeps steel grey), per-channel gains, contrast
    and gamma; sometimes grey. float32 (H, W, 3) in [0, 1]."""
    angle = np.deg2rad(rng.uniform(-cfg.hue_deg, cfg.hue_deg))
    axis = np.full(3, 1.0 / np.sqrt(3.0))
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)
    gains = 1.0 + rng.uniform(-cfg.channel_gain, cfg.channel_gain, 3)
    out = rgb @ (R.T * gains).astype(np.float32)
    if rng.random() < cfg.p_grey:
        out = np.repeat(out.mean(axis=2, keepdims=True), 3, axis=2)
    mean = out.mean()
    out = (out - mean) * (1.0 + rng.uniform(-cfg.contrast, cfg.contrast)) + mean
    return np.clip(out, 0.0, 1.0) ** rng.uniform(*cfg.gamma)


def vignette(rgb: np.ndarray, strength: float, rng: np.random.Generator) -> np.ndarray:
    """Light falling off toward the corners by up to `strength` (0..1), about a random centre."""
    h, w = rgb.shape[:2]
    cy, cx = rng.uniform(0, h), rng.uniform(0, w)
    yy, xx = np.mgrid[0:h, 0:w]
    r2 = ((yy - cy) ** 2 + (xx - cx) ** 2) / float(h * h + w * w)
    falloff = 1.0 - strength * np.clip(r2 * 2.0, 0.0, 1.0)
    return rgb * falloff[..., None].astype(np.float32)


def defocus(rgb: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian blur of `sigma_px` (px)."""
    return cv2.GaussianBlur(rgb, (0, 0), sigma_px) if sigma_px > 0 else rgb


def motion_blur(rgb: np.ndarray, length_px: float, angle_rad: float) -> np.ndarray:
    """A straight motion streak of `length_px` (px) at `angle_rad` in the image."""
    n = max(1, int(np.ceil(length_px)))
    kernel = np.zeros((2 * n + 1, 2 * n + 1), dtype=np.float32)
    c = np.array([n, n], dtype=float)
    for t in np.linspace(-length_px / 2, length_px / 2, 4 * n + 1):
        x, y = c + t * np.array([np.cos(angle_rad), np.sin(angle_rad)])
        kernel[int(np.rint(y)), int(np.rint(x))] += 1.0
    return cv2.filter2D(rgb, -1, kernel / kernel.sum(), borderType=cv2.BORDER_REFLECT)


def sensor_noise(rgb: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Read noise of `sigma` (fraction of full scale) plus shot noise that grows with the signal."""
    shot = np.sqrt(np.clip(rgb, 0.0, 1.0)) * sigma * rng.uniform(0.0, 1.0)
    noise = rng.standard_normal(rgb.shape, dtype=np.float32) * (sigma + shot)
    return np.clip(rgb + noise, 0.0, 1.0)


def jpeg(rgb: np.ndarray, quality: int) -> np.ndarray:
    """The image after JPEG encoding at `quality` (1..100) and decoding."""
    u8 = (np.clip(rgb, 0.0, 1.0) * _UINT8_MAX + 0.5).astype(np.uint8)
    ok, buf = cv2.imencode(".jpg", u8, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ConfigError(f"augment: JPEG encoding failed at quality {quality}")
    decoded = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if decoded is None:
        raise ConfigError(f"augment: JPEG decoding failed at quality {quality}")
    return decoded.astype(np.float32) / np.float32(_UINT8_MAX)


def augment(
    rgb: np.ndarray, mask: np.ndarray, size_px: int, cfg: AugmentConfig, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A (size, size) training crop: float32 RGB (H, W, 3) in [0, 1] and its bool mask, from a
    square uint8 RGB crop of any side (`size / zoom(...)` for a zoomed one) and its mask, with
    the camera effects drawn from `rng`."""
    img, mask = resize_crop(unit_rgb(rgb), mask, size_px)
    if rng.random() < cfg.p_colour:
        img = recolour(img, cfg, rng)
    if rng.random() < cfg.p_vignette:
        img = vignette(img, rng.uniform(0.0, cfg.vignette), rng)
    if rng.random() < cfg.p_defocus:
        img = defocus(img, rng.uniform(0.3, max(0.3, cfg.defocus_px)))
    if rng.random() < cfg.p_motion:
        img = motion_blur(img, rng.uniform(1.0, max(1.0, cfg.motion_px)), rng.uniform(0, np.pi))
    if rng.random() < cfg.p_noise:
        img = sensor_noise(img, rng.uniform(0.0, cfg.noise), rng)
    if rng.random() < cfg.p_jpeg:
        img = jpeg(img, int(rng.integers(cfg.jpeg_quality[0], cfg.jpeg_quality[1] + 1)))
    return np.ascontiguousarray(img, dtype=np.float32), mask
