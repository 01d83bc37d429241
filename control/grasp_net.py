"""The grasp-correction ensembles at run time: the ONNX export of a voting ensemble (five small
CNN classifiers, one ensemble per axis and arm, each member saying + or - along its axis; or the
Shared (x,y) baseline's members, each saying both directions) on ONNX Runtime. The torch
networks, for training and export, are `houston.control.grasp_net_torch`.

An ensemble's model takes each crop as (B, 3, H, W) float32 in [0, 1] (input `crop`; `crop_x`
and `crop_y` for Shared; H, W the crop size it was trained for, B any) and gives every member's
logits at once, `logits` (B, members, outputs): > 0 says move + along the output's axis.
"""

from __future__ import annotations

import shutil
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np
import onnxruntime as ort

from houston.core.errors import ConfigError
from houston.perception.onnx_session import KIND_KEY, image_batch, manifest_path, onnx_path, open_session

__all__ = [
    "INPUT_NAMES",
    "KINDS",
    "NETWORK_VERSION",
    "OUTPUT_NAME",
    "VERSION_KEY",
    "Ensemble",
    "copy_ensemble",
    "ensemble_files",
    "load_policy",
    "load_shipped",
    "majority",
    "policy_file",
    "policy_path",
    "shipped_policy",
]

# Checkpoints and their exports carry this; one made for another version of the networks is refused.
NETWORK_VERSION = 3
# The model's `houston_kind` for each ensemble kind, the metadata key of its network version,
# its inputs (one per crop, in order) and its output.
KINDS = {"axis": "grasp_axis", "shared": "grasp_shared"}
VERSION_KEY = "houston_network_version"
INPUT_NAMES = {"axis": ("crop",), "shared": ("crop_x", "crop_y")}
OUTPUT_NAME = "logits"


def majority(votes: np.ndarray) -> np.ndarray:
    """Majority of (members, outputs) votes of +1/-1 per output: (outputs,) of +1 or -1 (a tie
    is -1)."""
    return np.where(np.asarray(votes).sum(axis=0) > 0, 1, -1)


class Ensemble:
    """An exported ensemble voting on the direction along each of its outputs; `load` opens one."""

    def __init__(self, session: ort.InferenceSession, kind: str, path: Path) -> None:
        self.session, self.kind, self.path = session, kind, path
        self.input_names = [i.name for i in session.get_inputs()]
        self.input_hw = [tuple(i.shape[2:]) for i in session.get_inputs()]
        self.members = int(session.get_outputs()[0].shape[1])

    @property
    def crops(self) -> int:
        """How many crops a vote takes: 1 (axis) or 2 (Shared: the x and the y crop)."""
        return len(self.input_names)

    def logits(self, *crops: np.ndarray) -> np.ndarray:
        """Each member's logits (members, outputs) on one set of (H, W, 3) uint8 crops."""
        if len(crops) != self.crops:
            raise ConfigError(f"a {self.kind} grasp policy takes {self.crops} crop(s), got {len(crops)}")
        for crop, hw in zip(crops, self.input_hw, strict=True):
            if tuple(crop.shape[:2]) != hw:
                raise ConfigError(f"{self.path.name} takes {hw[0]}x{hw[1]} crops, got {crop.shape[:2]}")
        feed = {name: image_batch([crop]) for name, crop in zip(self.input_names, crops, strict=True)}
        (logits,) = self.session.run([OUTPUT_NAME], feed)
        return logits[0]

    def votes(self, *crops: np.ndarray) -> np.ndarray:
        """Each member's vote (+1 or -1): (members,) for one output, (members, outputs) for more."""
        v = np.where(self.logits(*crops) > 0, 1, -1)
        return v[:, 0] if v.shape[1] == 1 else v

    def directions(self, *crops: np.ndarray) -> np.ndarray:
        """Majority vote per output: (outputs,) of +1 (move +axis) or -1."""
        return majority(self.votes(*crops).reshape(self.members, -1))

    def direction(self, crop: np.ndarray) -> int:
        """Majority vote of a one-output ensemble: +1 or -1."""
        return int(self.directions(crop)[0])

    @staticmethod
    def load(path: Path, threads: int | None = None) -> Ensemble:
        """Open an ensemble: a .pt checkpoint (its export beside it is run) or an .onnx model;
        `threads` the session's intra-op threads (none: the process default)."""
        path = Path(path)
        session, metadata = open_session(path, "grasp policy", tuple(KINDS.values()), threads)
        version = metadata.get(VERSION_KEY, "none")
        if version != str(NETWORK_VERSION):
            raise ConfigError(
                f"{path} was made for an older grasp network (version {version},"
                f" this is {NETWORK_VERSION}); retrain it"
            )
        kind = next(k for k, v in KINDS.items() if v == metadata[KIND_KEY])
        return Ensemble(session, kind, path)


def load_shipped(arm: str, axis: str) -> Ensemble:
    """The shipped ensemble for an arm and axis, read from disk once per process (ensembles
    are stateless at inference, so every trial can share it)."""
    return load_policy(None, arm, axis)


@cache
def load_policy(folder: Path | None, arm: str, axis: str) -> Ensemble:
    """The ensemble for an arm and axis in `folder` (a `houston train grasp --out`; none: the
    shipped ones), read from disk once per process."""
    return Ensemble.load(policy_path(folder, arm, axis))


def policy_path(folder: Path | None, arm: str, axis: str) -> Path:
    """Path of the ensemble for an arm (PSM1/PSM2) and axis (x, y, or xy for Shared) in `folder`
    (none: the shipped control/weights/); its ONNX export is beside it."""
    if folder is None:
        return Path(str(resources.files("houston.control").joinpath("weights", policy_file(arm, axis))))
    return Path(folder) / policy_file(arm, axis)


def ensemble_files(folder: Path | None, arm: str, axis: str) -> tuple[Path, ...]:
    """The files of one ensemble in `folder` (none: the shipped): its checkpoint, the checkpoint's
    manifest, its ONNX model and the model's manifest."""
    checkpoint = policy_path(folder, arm, axis)
    model = onnx_path(checkpoint)
    return checkpoint, checkpoint.with_suffix(".json"), model, manifest_path(model)


def copy_ensemble(source: Path | None, out: Path, arm: str, axis: str) -> None:
    """Copy one ensemble's files that `source` (none: the shipped) has into the folder `out`."""
    for path in ensemble_files(source, arm, axis):
        if path.is_file():
            shutil.copy2(path, Path(out) / path.name)


def policy_file(arm: str, axis: str) -> str:
    """The file name of an arm's and axis's ensemble."""
    return f"grasp_{arm}_{axis}.pt"


def shipped_policy(arm: str, axis: str) -> Path:
    """Path of the shipped ensemble for an arm (PSM1/PSM2) and axis (x, y, or xy for Shared);
    its ONNX export is beside it."""
    return policy_path(None, arm, axis)
