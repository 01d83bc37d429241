"""Export of a torch network to ONNX for the runtime (needs the `train` extra: torch, onnx,
onnxscript), and the export of segmentation weights.

`export_onnx` runs torch's exporter (torch.export based, opset 18), stores every weight that
float16 holds exactly (the grasp ensembles' checkpoints are float16) as float16 with a cast that
ONNX Runtime folds at load, writes the model's metadata and its manifest (.onnx.json), and
checks the written model on ONNX Runtime against torch on the example inputs.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import logging
import platform
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import torch
from onnx import numpy_helper
from torch import nn

from houston.core.errors import HoustonError
from houston.perception.onnx_session import (
    KIND_KEY,
    SOURCE_SHA256_KEY,
    UINT8_MAX,
    manifest_path,
    onnx_path,
    open_session,
    sha256_file,
)
from houston.perception.segnet import INPUT_NAME, OUTPUT_NAME, SEGMENTATION_KIND, SIDE_MULTIPLE
from houston.perception.segnet_torch import SegmentationNet, checkpoint_state, load_segnet

__all__ = [
    "EXPORT_TOLERANCE",
    "OPSET",
    "SEGMENTATION_EXAMPLE_HW",
    "ExportError",
    "export_onnx",
    "export_segmentation",
]

OPSET = 18
# Largest |ONNX Runtime - torch| accepted on the example inputs at export.
EXPORT_TOLERANCE = 1e-4
# The example a segmentation network is traced on (px): any multiple of 4 works afterwards.
SEGMENTATION_EXAMPLE_HW = (192, 256)
_MIN_FLOAT16_ELEMENTS = 1024  # smaller weights stay float32: a cast node costs more than it saves


class ExportError(HoustonError):
    """The exported model does not compute what the torch network does."""


class _Probability(nn.Module):
    """A segmentation network as the runtime runs it: RGB (B, H, W, 3) uint8 -> needle
    probability (B, 1, H, W). The input's 1/255 is folded into the network's input convolution
    (a copy; exact, its padding is zeros), so the runtime neither scales nor converts the
    image in numpy: at 1280x720 that took longer than the patch network itself."""

    def __init__(self, net: SegmentationNet) -> None:
        super().__init__()
        self.net = copy.deepcopy(net)
        with torch.no_grad():
            self.net.input_conv().weight.mul_(1.0 / UINT8_MAX)

    def forward(self, rgb: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.net(rgb.permute(0, 3, 1, 2).float()))


def _shape(value: onnx.ValueInfoProto) -> list[int | str]:
    return [d.dim_param or d.dim_value for d in value.type.tensor_type.shape.dim]


def _float16_weights(model: onnx.ModelProto) -> int:
    """Store each float32 initializer that float16 holds exactly as float16 behind a Cast node;
    returns how many were."""
    graph = model.graph
    casts, stored = [], 0
    for init in graph.initializer:
        if init.data_type != onnx.TensorProto.FLOAT:
            continue
        value = numpy_helper.to_array(init)
        half = value.astype(np.float16)
        if value.size < _MIN_FLOAT16_ELEMENTS or not np.array_equal(half.astype(np.float32), value):
            continue
        name = init.name
        init.CopyFrom(numpy_helper.from_array(half, f"{name}__float16"))
        casts.append(onnx.helper.make_node("Cast", [f"{name}__float16"], [name], to=onnx.TensorProto.FLOAT))
        stored += 1
    nodes = casts + list(graph.node)
    del graph.node[:]
    graph.node.extend(nodes)
    return stored


def export_onnx(
    module: nn.Module,
    example: Sequence[torch.Tensor],
    input_names: Sequence[str],
    output_names: Sequence[str],
    dynamic_shapes: Sequence[Mapping[int, object]],
    source: Path,
    out: Path,
    kind: str,
    extra: Mapping[str, str] | None = None,
) -> dict:
    """Export `module` (eval mode) traced on `example` inputs to `out` (.onnx), its inputs'
    dynamic axes given as torch.export Dims per input; `source` is the checkpoint it came from,
    `kind` the model's `houston_kind`, `extra` more metadata. Writes the manifest beside it and
    returns it; ExportError if ONNX Runtime disagrees with torch on `example`."""
    module = module.eval()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    quiet = io.StringIO()
    exporter_log = logging.getLogger("torch.onnx")
    level = exporter_log.level
    exporter_log.setLevel(logging.ERROR)
    try:
        with contextlib.redirect_stdout(quiet), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            program = torch.onnx.export(
                module,
                tuple(example),
                dynamo=True,
                opset_version=OPSET,
                input_names=list(input_names),
                output_names=list(output_names),
                dynamic_shapes=tuple(dict(d) for d in dynamic_shapes),
                external_data=False,
                verbose=False,
            )
    finally:
        exporter_log.setLevel(level)
    if program is None:
        raise ExportError(f"torch's exporter wrote no model for {source}")
    model = program.model_proto
    float16_weights = _float16_weights(model)
    metadata = {KIND_KEY: kind, SOURCE_SHA256_KEY: sha256_file(source), **(extra or {})}
    onnx.helper.set_model_props(model, metadata)
    onnx.checker.check_model(model)
    onnx.save(model, str(out))
    session, _ = open_session(out, "exported", (kind,))
    with torch.inference_mode():
        expected = module(*example)
    got = session.run([output_names[0]], dict(zip(input_names, (x.numpy() for x in example), strict=True)))
    diff = float(np.max(np.abs(got[0] - expected.numpy())))
    if not diff <= EXPORT_TOLERANCE:
        raise ExportError(f"{out} differs from torch by {diff:.2g} (> {EXPORT_TOLERANCE:g}) on the example")
    manifest = {
        "source": source.name,
        "source_sha256": metadata[SOURCE_SHA256_KEY],
        "kind": kind,
        "opset": OPSET,
        "inputs": {v.name: _shape(v) for v in model.graph.input},
        "outputs": {v.name: _shape(v) for v in model.graph.output},
        "metadata": metadata,
        "float16_stored_weights": float16_weights,
        "max_abs_diff_at_export": diff,
        "torch": torch.__version__,
        "onnx": onnx.__version__,
        "onnxruntime": ort.__version__,
        "machine": platform.machine(),
        "command": f"houston export onnx --weights {source.name}",
    }
    manifest_path(out).write_text(json.dumps(manifest, indent=2) + "\n")
    return manifest


def export_segmentation(weights: Path, out: Path | None = None) -> Path:
    """Export segmentation weights (.pt) to `out` (default: the .onnx beside them), H and W
    dynamic (multiples of 4) and the batch too; returns the model's path."""
    weights = Path(weights)
    out = Path(out) if out is not None else onnx_path(weights)
    net = load_segnet(weights)
    batch = torch.export.Dim("batch", min=1, max=64)
    quarter_h = torch.export.Dim("quarter_height", min=1, max=4096)
    quarter_w = torch.export.Dim("quarter_width", min=1, max=4096)
    h, w = SEGMENTATION_EXAMPLE_HW
    example = torch.randint(
        0, UINT8_MAX + 1, (2, h, w, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(0)
    )
    export_onnx(
        _Probability(net),
        [example],
        [INPUT_NAME],
        [OUTPUT_NAME],
        [{0: batch, 1: SIDE_MULTIPLE * quarter_h, 2: SIDE_MULTIPLE * quarter_w}],
        weights,
        out,
        SEGMENTATION_KIND,
        {"houston_width": str(net.width), "houston_arch": checkpoint_state(net)["arch"]},
    )
    return out
