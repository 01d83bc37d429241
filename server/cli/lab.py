"""`houston lab`: the whole lab workflow on a lab bench stand-in, one resumable command, and
its report."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated

import tyro

from houston.server.cli.options import input_folder, output_folder
from houston.server.eval.lab import LabConfig

__all__ = ["Lab"]


@dataclass(frozen=True)
class Lab:
    """Run the lab workflow on the ray caster's look `--look` into DATA: stereo snapshots, their
    masks labelled by the scripted operator, the segmentation fine-tuned from the shipped
    weights and No-Sim-Data trained on the labels alone, demonstrations per receiving arm, the
    grasp policies, Table I's lines, the zero-shot line and the label curve; each step a
    `houston` command (logged in DATA/logs, journalled in DATA/lab.json), side by side where
    they can be. Run it again after a kill to go on. With `--out`, the report (README.md,
    lab_summary.json, the runs' reports, the lab's segmentation weights) goes there."""

    data: Path
    """folder of the lab's data: snapshots, labels, weights, demonstrations, runs (made if new; resumed)"""
    out: Path | None = None
    """folder of the report (e.g. docs/eval/labA); none: no report"""
    workflow: Annotated[LabConfig, tyro.conf.arg(name="")] = field(default_factory=LabConfig)
    pybullet: Path | None = None
    """folder of a pybullet `houston eval` report (e.g. docs/eval) to set beside the lab's; none: none"""
    beside: Path | None = None
    """folder of another lab's report (e.g. docs/eval/labA) to set beside this one; none: none"""

    def __post_init__(self) -> None:
        output_folder("data", self.data)
        if self.out is not None:
            output_folder("out", self.out)
        for option, folder in (("pybullet", self.pybullet), ("beside", self.beside)):
            if folder is not None:
                input_folder(option, folder)

    def run(self) -> None:
        from houston.server.eval.lab import run_lab

        journal = run_lab(self.workflow, self.data)
        if self.out is not None:
            from houston.server.eval.report.lab import write_lab_report

            report = write_lab_report(self.workflow, self.data, journal, self.out, self.pybullet, self.beside)
            print(f"lab report: {report}")
