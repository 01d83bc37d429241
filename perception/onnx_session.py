"""ONNX Runtime sessions of the shipped networks: where an exported model lives beside its torch
checkpoint, the CPU provider, the thread counts, and the check that a model is the export of the
checkpoint beside it.

An exported model `W.onnx` sits beside its checkpoint `W.pt`, with its manifest `W.onnx.json`
(what it came from: the checkpoint's sha256, the opset, the input and output names, the versions
that exported it); the model carries the same facts in its metadata (`houston_kind`,
`houston_source_sha256`), which is what the runtime reads. Inference needs onnxruntime only:
torch is for training and export.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import onnxruntime as ort

from houston.core.errors import ConfigError

__all__ = [
    "ALLOW_SPINNING",
    "ARENA_SAME_AS_REQUESTED",
    "CHECKPOINT_SUFFIX",
    "DEFAULT_INTRA_OP_THREADS",
    "EXPORT_COMMAND",
    "GRAPH_OPTIMIZATION",
    "INTER_OP_THREADS",
    "KIND_KEY",
    "MANIFEST_SUFFIX",
    "MAX_THREADS",
    "ONNX_SUFFIX",
    "PROVIDERS",
    "SOURCE_SHA256_KEY",
    "SPINNING_KEYS",
    "UINT8_MAX",
    "USE_ENV_ALLOCATORS_KEY",
    "SessionConfig",
    "check_threads",
    "default_threads",
    "image_batch",
    "manifest_path",
    "onnx_path",
    "open_session",
    "read_manifest",
    "set_default_threads",
    "sha256_file",
]

ONNX_SUFFIX = ".onnx"
CHECKPOINT_SUFFIX = ".pt"
MANIFEST_SUFFIX = ".onnx.json"
PROVIDERS = ["CPUExecutionProvider"]
# Intra-op threads of a session: one per process, since evaluation runs one trial process per
# core and a second thread pays only on an idle machine (docs/calibration.md, Perception).
DEFAULT_INTRA_OP_THREADS = 1
INTER_OP_THREADS = 1
# Pool threads sleep between operators instead of busy-waiting, which takes CPU time from
# whatever runs beside them.
ALLOW_SPINNING = "0"
SPINNING_KEYS = ("session.intra_op.allow_spinning", "session.inter_op.allow_spinning")
# All graph optimisations (operator fusion, the blocked NCHWc layout).
GRAPH_OPTIMIZATION = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
# The sessions of a process share one CPU arena that grows by what is asked (not to the next
# power of two), so that sessions that once ran a large frame do not each keep its memory.
ARENA_SAME_AS_REQUESTED = 1
USE_ENV_ALLOCATORS_KEY = "session.use_env_allocators"
_arena_registered = False
MAX_THREADS = 64


def check_threads(threads: int, option: str = "--threads") -> None:
    """ConfigError naming `option` unless `threads` is a thread count a session or torch takes."""
    if not 1 <= threads <= MAX_THREADS:
        raise ConfigError(f"{option} must be within 1..{MAX_THREADS}, got {threads}")


KIND_KEY = "houston_kind"
SOURCE_SHA256_KEY = "houston_source_sha256"
EXPORT_COMMAND = "houston export onnx --weights"
_READ_CHUNK_BYTES = 1 << 20
UINT8_MAX = 255
"""The brightest value of an 8-bit image channel: the models' inputs are this image over it."""


@dataclass(frozen=True)
class SessionConfig:
    """Threads of one ONNX Runtime session: `intra_op_threads` (1..64) per operator."""

    intra_op_threads: int = DEFAULT_INTRA_OP_THREADS

    def __post_init__(self) -> None:
        check_threads(self.intra_op_threads, "threads")


_default = SessionConfig()


def set_default_threads(threads: int) -> None:
    """Intra-op threads (1..64) of the sessions this process opens from now on without a count
    of their own (what torch.set_num_threads was: shipped networks are opened once and cached)."""
    global _default
    _default = SessionConfig(threads)


def default_threads() -> int:
    """Intra-op threads of a session opened without a count of its own."""
    return _default.intra_op_threads


def _register_shared_arena() -> None:
    """Register the process-wide CPU arena the sessions use (once per process)."""
    global _arena_registered
    if not _arena_registered:
        info = ort.OrtMemoryInfo("Cpu", ort.OrtAllocatorType.ORT_ARENA_ALLOCATOR, 0, ort.OrtMemType.DEFAULT)
        ort.create_and_register_allocator(info, ort.OrtArenaCfg(0, ARENA_SAME_AS_REQUESTED, -1, -1))
        _arena_registered = True


def image_batch(images: list[np.ndarray]) -> np.ndarray:
    """Same-sized (H, W, 3) uint8 images -> the grasp policies' input (B, 3, H, W) float32 in [0, 1]."""
    return np.ascontiguousarray(np.stack(images).transpose(0, 3, 1, 2), dtype=np.float32) / np.float32(
        UINT8_MAX
    )


def onnx_path(weights: Path) -> Path:
    """The ONNX model of `weights`: the file itself (.onnx) or the one beside a checkpoint (.pt)."""
    weights = Path(weights)
    if weights.suffix == ONNX_SUFFIX:
        return weights
    if weights.suffix == CHECKPOINT_SUFFIX:
        return weights.with_suffix(ONNX_SUFFIX)
    raise ConfigError(f"{weights}: weights are a .pt checkpoint or its .onnx export")


def manifest_path(model: Path) -> Path:
    """The manifest beside an ONNX model: W.onnx -> W.onnx.json."""
    return Path(model).with_suffix(MANIFEST_SUFFIX)


def sha256_file(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_READ_CHUNK_BYTES):
            digest.update(chunk)
    return digest.hexdigest()


def read_manifest(model: Path) -> dict:
    """The manifest of an ONNX model ({} if it has none)."""
    path = manifest_path(model)
    return json.loads(path.read_text()) if path.exists() else {}


def _missing(weights: Path, model: Path) -> str:
    if weights != model and weights.exists():
        return f"no {model.name} beside it; export it with `{EXPORT_COMMAND} {weights}`"
    return "No such file or directory"


def open_session(
    weights: Path, what: str, kinds: tuple[str, ...], threads: int | None = None
) -> tuple[ort.InferenceSession, dict[str, str]]:
    """The CPU session of the model of `weights` (.pt or .onnx) and the model's metadata; `what`
    names the weights in errors ("segmentation weights"), `kinds` the `houston_kind`s accepted.
    Given a checkpoint, the model must be its export (the sha256 it records is the checkpoint's).
    ConfigError on a missing, unreadable, foreign or stale model."""
    weights = Path(weights)
    model = onnx_path(weights)
    if not model.is_file():
        raise ConfigError(f"cannot load {what} {weights}: {_missing(weights, model)}")
    options = ort.SessionOptions()
    options.intra_op_num_threads = SessionConfig(threads).intra_op_threads if threads else default_threads()
    options.inter_op_num_threads = INTER_OP_THREADS
    options.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    options.graph_optimization_level = GRAPH_OPTIMIZATION
    for key in SPINNING_KEYS:
        options.add_session_config_entry(key, ALLOW_SPINNING)
    _register_shared_arena()
    options.add_session_config_entry(USE_ENV_ALLOCATORS_KEY, "1")
    options.log_severity_level = 3  # errors only: a model's load is reported through ConfigError
    try:
        session = ort.InferenceSession(str(model), options, providers=PROVIDERS)
    except Exception as exc:  # onnxruntime raises its own exception types on a file that is no model
        kind = type(exc).__name__
        raise ConfigError(f"cannot load {what} {model}: not an ONNX model ({kind})") from None
    metadata = dict(session.get_modelmeta().custom_metadata_map)
    if metadata.get(KIND_KEY) not in kinds:
        raise ConfigError(f"{model} is not a HOUSTON {what} model")
    if weights != model and weights.exists() and metadata.get(SOURCE_SHA256_KEY) != sha256_file(weights):
        raise ConfigError(
            f"{model} is not the export of {weights} (their sha256 differ); "
            f"export it again with `{EXPORT_COMMAND} {weights}`"
        )
    return session, metadata
