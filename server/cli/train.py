"""Training and export commands (the train extra): `train segmentation`, `train grasp` and
`export onnx`. Their options are the training configs themselves (`TrainConfig`,
`GraspTrainConfig`), checked where they are made; torch is imported only once those hold."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal

import tyro

from houston.control.grasp_train_config import GraspTrainConfig
from houston.core.errors import HoustonError
from houston.perception.train_config import TrainConfig
from houston.server.cli.options import input_folder, output_file, output_folder, training_extra

__all__ = ["Export", "TrainGrasp", "TrainSegmentation"]


@dataclass(frozen=True)
class TrainSegmentation:
    """Train the segmentation network: pre-train on floating needles, fine-tune on in-gripper
    ones (with a share of floating ones), camera effects drawn on every crop; OUT is the weights
    file, written with its manifest (.json) and ONNX export (.onnx). `--from W.pt` fine-tunes
    those weights only (`--finetune-epochs`) on DATA's in-gripper set, e.g. a lab's labelled
    images (`houston label masks --out DATA`); `--no-sim` on such DATA trains on them alone."""

    data: Path
    """folder made by `houston datagen` (floating/ and in_gripper/) or `houston label masks` (in_gripper/)"""
    out: Path
    """file path of the weights to write (.pt)"""
    from_: Annotated[Path | None, tyro.conf.arg(name="from")] = None
    """segmentation weights (.pt) to fine-tune instead of training anew; none: train anew"""
    training: Annotated[TrainConfig, tyro.conf.arg(name="")] = field(default_factory=TrainConfig)

    def __post_init__(self) -> None:
        training_extra("train segmentation")
        input_folder("data", self.data)
        output_file("out", self.out, new_folders=True)
        if self.from_ is not None:
            if not self.from_.is_file():
                raise HoustonError(f"--from {self.from_} does not exist")
            if self.training.no_sim:
                raise HoustonError("--from fine-tunes weights; --no-sim trains anew on DATA alone: give one")

    def run(self) -> None:
        from houston.perception.train_seg import train_segmentation

        manifest = train_segmentation(self.data, self.out, self.training, start=self.from_)
        before = manifest.get("iou_in_gripper_val_before")
        was = "" if before is None else f" (before fine-tuning {before:.3f})"
        print(f"wrote {self.out}: held-out in-gripper IoU {manifest['iou_in_gripper_val']:.3f}{was}")


@dataclass(frozen=True)
class TrainGrasp:
    """Train the grasp-policy ensembles and the Shared baseline; OUT is the folder for
    grasp_{arm}_{axis}.pt. `--only` trains some of them, e.g. one arm per process. `--data` takes
    one folder or several (pooled); `--from DIR` fine-tunes DIR's ensembles (e.g. the shipped
    control/weights/) instead of training anew, and prints their held-out accuracy before."""

    data: tuple[Path, ...]
    """one or more folders of demonstrations (`houston collect` or the console's labels), pooled"""
    out: Path
    """folder to write the ensembles into"""
    from_: Annotated[Path | None, tyro.conf.arg(name="from")] = None
    """folder of ensembles to fine-tune (a `train grasp --out`; control/weights/: the shipped); none: anew"""
    training: Annotated[GraspTrainConfig, tyro.conf.arg(name="")] = field(default_factory=GraspTrainConfig)

    def __post_init__(self) -> None:
        training_extra("train grasp")
        if not self.data:
            raise HoustonError("--data needs at least one folder")
        for folder in self.data:
            input_folder("data", folder)
        if self.from_ is not None:
            input_folder("from", self.from_)
        output_folder("out", self.out)

    def run(self) -> None:
        from houston.control.train_grasp import FAR_ACCURACY_KEY, FAR_OFFSET_MM, train_grasp

        for name, m in train_grasp(self.data, self.out, self.training, start=self.from_).items():
            far, far_before = m[FAR_ACCURACY_KEY], m.get(f"{FAR_ACCURACY_KEY}_before")
            line = f"{name}: {m['train_samples']} demonstrations, held-out accuracy {m['val_accuracy']:.3f}"
            line += "" if far is None else f" ({far:.3f} on offsets >= {FAR_OFFSET_MM:g} mm)"
            if "val_accuracy_before" in m:
                line += f"; before fine-tuning {m['val_accuracy_before']:.3f}"
                line += "" if far_before is None else f" ({far_before:.3f})"
            print(line)


@dataclass(frozen=True)
class Export:
    """Export a checkpoint, segmentation weights or a grasp-policy ensemble, to the ONNX model
    the runtime runs (`houston export onnx`), with its manifest (.onnx.json) beside it; needs the
    train extra."""

    model_format: tyro.conf.Positional[Literal["onnx"]]
    """the format to export to: onnx"""
    weights: Path
    """file path of the checkpoint (.pt)"""
    out: Path | None = None
    """file path of the ONNX model to write (.onnx); none: beside the checkpoint"""

    def __post_init__(self) -> None:
        training_extra("export onnx")
        if not self.weights.is_file():
            what = "is a folder" if self.weights.exists() else "does not exist"
            raise HoustonError(f"--weights {self.weights} {what}")
        if self.out is not None:
            if self.out.suffix != ".onnx":
                raise HoustonError(f"--out {self.out} must end in .onnx")
            output_file("out", self.out)

    def run(self) -> None:
        from houston.control.grasp_export import export_checkpoint

        path = export_checkpoint(self.weights, self.out)
        print(f"wrote {path} and {path.with_suffix('.onnx.json').name}")
