"""int8 segmentation models: ONNX Runtime's static quantisation (QDQ, per-channel int8 weights,
uint8 activations) of an exported segmentation model, calibrated on RGB images.

Needs the `onnx` package (the train extra); the quantised model keeps the source's metadata, so
`Segmenter` opens it like the fp32 export.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from houston.core.errors import ConfigError
from houston.perception.segnet import INPUT_NAME, padded_batch

__all__ = ["PREPROCESSED_SUFFIX", "quantize_segmentation"]

PREPROCESSED_SUFFIX = ".pre.onnx"


def quantize_segmentation(model: Path, out: Path, calibration: list[np.ndarray]) -> Path:
    """Write the int8 model of the fp32 segmentation model `model` (.onnx) to `out`, its
    activation ranges calibrated (min/max) on `calibration` (RGB (H, W, 3) uint8 images, any
    sizes); returns `out`. ConfigError without calibration images or without the onnx package."""
    if not calibration:
        raise ConfigError("int8 quantisation needs at least one calibration image")
    try:
        from onnxruntime.quantization import (
            CalibrationDataReader,
            CalibrationMethod,
            QuantFormat,
            QuantType,
            quantize_static,
        )
        from onnxruntime.quantization.shape_inference import quant_pre_process
    except ImportError as exc:
        raise ConfigError(f"int8 quantisation needs the onnx package (the train extra): {exc}") from None

    class _Images(CalibrationDataReader):
        def __init__(self) -> None:
            self._feeds = iter([{INPUT_NAME: padded_batch([im])} for im in calibration])

        def get_next(self) -> dict[str, np.ndarray] | None:
            return next(self._feeds, None)

    out = Path(out)
    pre = out.with_suffix(PREPROCESSED_SUFFIX)
    quant_pre_process(str(model), str(pre), skip_symbolic_shape=True)
    quantize_static(
        str(pre),
        str(out),
        _Images(),
        quant_format=QuantFormat.QDQ,
        activation_type=QuantType.QUInt8,
        weight_type=QuantType.QInt8,
        per_channel=True,
        calibrate_method=CalibrationMethod.MinMax,
    )
    pre.unlink()
    return out
