"""What a camera does to the light it gets: defocus (thin lens), lens blur, motion blur,
vignetting, exposure and white balance, sensor noise (shot and read noise, on a Bayer mosaic
demosaiced as a camera's ISP does), the tone curve, and JPEG compression.

Images are (H, W, 3) float32 linear radiance in, (H, W, 3) uint8 sRGB-like out; a window's
effects that depend on the place in the frame (vignetting, the Bayer phase, JPEG blocks) are
computed in full-image pixels from the window's origin (u0, v0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import ConfigError, HoustonError

__all__ = [
    "DEFOCUS_RADII_PX",
    "JPEG_BLOCK_PX",
    "CameraEffects",
    "Frame",
    "apply_effects",
    "defocus",
    "jpeg",
    "motion_kernel",
    "sensor",
    "tone",
    "vignette",
]

RGB = tuple[float, float, float]

# Blur radii (px) of the defocus stack; a pixel's circle of confusion picks between two of them.
DEFOCUS_RADII_PX = (0.0, 0.75, 1.5, 2.5, 4.0, 6.0)
JPEG_BLOCK_PX = 16  # a 4:2:0 JPEG's macroblock: windows are compressed on the frame's grid
_BIT_DEPTH = 65535.0
_MOTION_TAPS = 32
_ADC_LEVELS = 4096
_RGGB = ((0, 1), (1, 2))  # channel at (row parity, column parity)

# OpenCV names a Bayer layout by its second row's first two pixels (RGGB reads as "BG").
_BAYER_CODES = {(0, 0): cv2.COLOR_BayerBG2RGB, (1, 0): cv2.COLOR_BayerGB2RGB}
_BAYER_CODES |= {(0, 1): cv2.COLOR_BayerGR2RGB, (1, 1): cv2.COLOR_BayerRG2RGB}


@dataclass(frozen=True)
class CameraEffects:
    """One camera's imperfections (px are full-image pixels).

    exposure: factor from scene radiance to sensor signal (1 = full well);
    focus_offset_m: focus distance minus the workspace centre's depth (m);
    aperture_px: defocus blur radius (px) of a point at infinity;
    lens_sigma_px: sigma (px) of the lens's Gaussian blur;
    motion_px, motion_angle_rad: length (px) and direction of the motion blur streak;
    vignetting: light lost in the image corners (0..1);
    white_balance: gain per channel (a cast the camera did not correct);
    shot_noise: noise variance per unit of signal; read_noise: noise sigma (signal units);
    bayer: noise on an RGGB mosaic and demosaicing, else on each channel;
    gamma, contrast: tone curve (gamma > 0, S-curve weight 0..1);
    jpeg_quality: 1..100, or 0 for no compression.
    """

    exposure: float = 1.0
    focus_offset_m: float = 0.0
    aperture_px: float = 0.0
    lens_sigma_px: float = 0.0
    motion_px: float = 0.0
    motion_angle_rad: float = 0.0
    vignetting: float = 0.0
    white_balance: RGB = (1.0, 1.0, 1.0)
    shot_noise: float = 0.0
    read_noise: float = 0.0
    bayer: bool = False
    gamma: float = 2.2
    contrast: float = 0.0
    jpeg_quality: int = 0

    def __post_init__(self) -> None:
        for name in ("exposure", "gamma"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"effects.{name}: must be positive, got {getattr(self, name)!r}")
        for name in ("aperture_px", "lens_sigma_px", "motion_px", "shot_noise", "read_noise"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"effects.{name}: must be >= 0, got {getattr(self, name)!r}")
        for name in ("vignetting", "contrast"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"effects.{name}: must be within 0..1, got {getattr(self, name)!r}")
        if not 0 <= self.jpeg_quality <= 100:
            raise ConfigError(f"effects.jpeg_quality: must be within 0..100, got {self.jpeg_quality!r}")

    @property
    def margin_px(self) -> int:
        """Pixels around a window that its blurs reach into."""
        reach = max(DEFOCUS_RADII_PX) + 3 * self.lens_sigma_px + self.motion_px / 2
        return math.ceil(reach) + 2


def _disc_kernel(radius_px: float) -> np.ndarray:
    """Normalised disc (2k+1, 2k+1), its rim antialiased."""
    k = math.ceil(radius_px)
    y, x = np.mgrid[-k : k + 1, -k : k + 1]
    w = np.clip(radius_px + 0.5 - np.hypot(x, y), 0, 1).astype(np.float32)
    return w / w.sum()


def defocus(image: np.ndarray, depth_m: np.ndarray, focus_m: float, aperture_px: float) -> np.ndarray:
    """Thin-lens defocus: each pixel blurred by its circle of confusion, aperture_px·|1 - focus/z|
    (px), blended between the two nearest radii of the blur stack."""
    if aperture_px <= 0:
        return image
    coc = np.clip(aperture_px * np.abs(1.0 - focus_m / np.maximum(depth_m, 1e-6)), 0, DEFOCUS_RADII_PX[-1])
    radii = np.asarray(DEFOCUS_RADII_PX, np.float32)
    largest = float(coc.max())
    out = np.zeros_like(image)
    for i, r in enumerate(radii):
        if i > 0 and radii[i - 1] >= largest:
            break
        hat = np.interp(coc, radii, np.eye(len(radii))[i]).astype(np.float32)
        if not hat.any():
            continue
        layer = (
            image
            if r == 0
            else cv2.filter2D(image, -1, _disc_kernel(float(r)), borderType=cv2.BORDER_REFLECT)
        )
        out += hat[..., None] * layer
    return out


def motion_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """Normalised streak of `length_px` along `angle_rad` (from +u toward +v), bilinear taps."""
    k = math.ceil(length_px / 2) + 1
    kernel = np.zeros((2 * k + 1, 2 * k + 1), np.float32)
    s = np.linspace(-length_px / 2, length_px / 2, _MOTION_TAPS)
    x, y = k + s * math.cos(angle_rad), k + s * math.sin(angle_rad)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    for dx, dy, w in (
        (0, 0, (1 - fx) * (1 - fy)),
        (1, 0, fx * (1 - fy)),
        (0, 1, (1 - fx) * fy),
        (1, 1, fx * fy),
    ):
        np.add.at(kernel, (y0 + dy, x0 + dx), w)
    return kernel / kernel.sum()


def vignette(
    shape: tuple[int, int], u0: int, v0: int, cx: float, cy: float, full: tuple[int, int], strength: float
) -> np.ndarray:
    """(H, W, 1) gain: 1 at the principal point (cx, cy) falling quadratically to 1 - strength at
    the farthest corner of the full image (width, height); window origin (u0, v0)."""
    h, w = shape
    v, u = np.mgrid[v0 : v0 + h, u0 : u0 + w].astype(np.float32)
    corner2 = max((cx - c) ** 2 + (cy - r) ** 2 for c in (0, full[0] - 1) for r in (0, full[1] - 1))
    gain = 1.0 - strength * ((u - cx) ** 2 + (v - cy) ** 2) / corner2
    return np.clip(gain, 0, 1)[..., None]


def sensor(signal: np.ndarray, fx: CameraEffects, u0: int, v0: int, rng: np.random.Generator) -> np.ndarray:
    """Signal (H, W, 3) in full-well units -> noisy, clipped (H, W, 3) float32 in 0..1; with a Bayer
    mosaic, each pixel keeps one channel (RGGB from the full image's top-left) before noise and is
    demosaiced after."""
    if not fx.bayer:
        sigma = np.sqrt(fx.shot_noise * np.maximum(signal, 0) + fx.read_noise**2)
        return np.clip(signal + sigma * rng.standard_normal(signal.shape, dtype=np.float32), 0, 1)
    h, w = signal.shape[:2]
    mosaic = np.empty((h, w), np.float32)
    for dv in (0, 1):
        for du in (0, 1):
            channel = _RGGB[(v0 + dv) % 2][(u0 + du) % 2]
            mosaic[dv::2, du::2] = signal[dv::2, du::2, channel]
    sigma = np.sqrt(fx.shot_noise * np.maximum(mosaic, 0) + fx.read_noise**2)
    mosaic = np.clip(mosaic + sigma * rng.standard_normal(mosaic.shape, dtype=np.float32), 0, 1)
    raw = np.round(mosaic * _BIT_DEPTH).astype(np.uint16)
    rgb = cv2.cvtColor(raw, _BAYER_CODES[(u0 % 2, v0 % 2)])
    return rgb.astype(np.float32) / np.float32(_BIT_DEPTH)


def tone(linear: np.ndarray, gamma: float, contrast: float) -> np.ndarray:
    """Linear 0..1 -> display uint8 through a 12-bit converter: gamma, then an S-curve of weight
    `contrast`."""
    y = np.power(np.linspace(0.0, 1.0, _ADC_LEVELS), 1.0 / gamma)
    lut = np.round(((1 - contrast) * y + contrast * (y * y * (3 - 2 * y))) * 255).astype(np.uint8)
    codes = np.clip(linear * np.float32(_ADC_LEVELS - 1) + np.float32(0.5), 0, _ADC_LEVELS - 1).astype(
        np.int32
    )
    return lut[codes]


def jpeg(rgb: np.ndarray, quality: int) -> np.ndarray:
    """An RGB uint8 image through JPEG at `quality` (0: unchanged)."""
    if quality == 0:
        return rgb
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, quality])
    decoded = cv2.imdecode(data, cv2.IMREAD_COLOR) if ok else None
    if decoded is None:
        raise HoustonError(f"OpenCV could not round-trip a {rgb.shape} image through JPEG")
    return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)


@dataclass(frozen=True)
class Frame:
    """Where a window sits: its origin (u0, v0) in the full image (px), the principal point (px)
    and the full image's size (width, height)."""

    u0: int
    v0: int
    cx: float
    cy: float
    size: tuple[int, int]


def apply_effects(
    radiance: np.ndarray,
    depth_m: np.ndarray,
    fx: CameraEffects,
    frame: Frame,
    focus_m: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The image (H, W, 3) uint8 a camera with effects `fx` records of linear radiance (H, W, 3)
    with z-depth (H, W) (m), focused at `focus_m`; noise drawn from `rng`."""
    image = defocus(radiance.astype(np.float32), depth_m, focus_m, fx.aperture_px)
    if fx.lens_sigma_px > 0:
        image = cv2.GaussianBlur(image, (0, 0), fx.lens_sigma_px, borderType=cv2.BORDER_REFLECT)
    if fx.motion_px > 0:
        image = cv2.filter2D(
            image, -1, motion_kernel(fx.motion_px, fx.motion_angle_rad), borderType=cv2.BORDER_REFLECT
        )
    gain = vignette(image.shape[:2], frame.u0, frame.v0, frame.cx, frame.cy, frame.size, fx.vignetting)
    signal = image * gain * np.float32(fx.exposure) * np.asarray(fx.white_balance, np.float32)
    return jpeg(tone(sensor(signal, fx, frame.u0, frame.v0, rng), fx.gamma, fx.contrast), fx.jpeg_quality)
