"""`houston label masks`: label needle masks on a folder of stereo snapshots (a lab's own
images), in the browser (the Masks tab) or with the scripted operator."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from houston.core.errors import HoustonError
from houston.server.cli.options import SignIn, SignInOption, input_folder, output_folder
from houston.sim.needle import TRAINING_NEEDLE

__all__ = ["LabelMasks", "LabelStatus"]


@dataclass(frozen=True)
class LabelMasks:
    """Label the needle's mask on each snapshot under PAIRS (`houston snapshot --stereo --count
    N`, or a robot's): the current network proposes the mask and the circle it fits; accept,
    correct (click points on the wire: the circle of known radius is fitted to them and drawn in
    both images; paint or erase) or reject. Labels go to
    OUT (labels.jsonl and OUT/in_gripper, what `houston train segmentation --from W.pt --data
    OUT` reads); run again to resume. `--scripted`: the scripted operator labels every pair as a
    person does, clicking on the wire it sees (simulated snapshots only: its eyes are their truth
    masks), and the actions are counted."""

    pairs: Path
    """folder of stereo snapshot folders (left.png, right.png, left.yaml, right.yaml, gripper.json)"""
    out: Path
    """folder of the labels (made if new; what is there is kept and resumed)"""
    weights: Path | None = None
    """segmentation weights (.pt or .onnx) that propose the masks; none: the shipped ones"""
    scripted: bool = False
    """label every pair with the scripted operator instead of a person in the browser"""
    host: str = "127.0.0.1"
    """address to serve on, an IP address or host name; not 127.0.0.1, ::1, localhost: browsers sign in"""
    port: int = 8090
    """TCP port to serve on, 0..65535 (0: any free port, printed); a taken port is an error"""
    radius_m: float | None = None
    """the needle's radius, m in 0.001..0.05; none: each snapshot's gripper.json radius_m"""
    wire_diameter_m: float = TRAINING_NEEDLE.wire_diameter_m
    """the needle wire's diameter, m in 0.0001..0.002 (the width its arc is drawn at)"""
    sign_in: SignInOption = field(default_factory=SignIn)

    def __post_init__(self) -> None:
        input_folder("pairs", self.pairs)
        output_folder("out", self.out)
        if not 0 <= self.port <= 65535:
            raise HoustonError(f"--port must be in 0..65535 (0: any free port), got {self.port}")
        if self.radius_m is not None and not 0.001 <= self.radius_m <= 0.05:
            raise HoustonError(f"--radius-m must be within 0.001..0.05, got {self.radius_m}")
        if not 0.0001 <= self.wire_diameter_m <= 0.002:
            raise HoustonError(f"--wire-diameter-m must be within 0.0001..0.002, got {self.wire_diameter_m}")
        if self.weights is not None and not self.weights.is_file():
            raise HoustonError(f"--weights {self.weights} does not exist")

    def run(self) -> None:
        from houston.server.datasets.mask_labels import MaskLabelSession
        from houston.server.datasets.pair_estimates import make_estimator
        from houston.server.datasets.scripted_labeller import ScriptedOperator

        session = MaskLabelSession(
            self.pairs, self.out, make_estimator(self.weights), self.wire_diameter_m, self.radius_m
        )
        if not self.scripted:
            from houston.server.console.label_app import serve_mask_labels

            serve_mask_labels(session, self.host, self.port, self.sign_in.access(self.host))
            return
        operator = ScriptedOperator()
        t0 = time.perf_counter()
        while not session.done:
            operator.label(session)
        print(session.status())
        print(f"{session.store.tally().line()}; {time.perf_counter() - t0:.1f} s")


@dataclass(frozen=True)
class LabelStatus:
    """How far the labelling in OUT has got: accepted and rejected pairs, the operator's actions
    per image, how many accepted pairs were corrected."""

    out: Path
    """folder of the labels (`houston label masks --out`)"""

    def __post_init__(self) -> None:
        input_folder("out", self.out)

    def run(self) -> None:
        from houston.server.datasets.mask_labels import JOURNAL, MaskLabels

        if not (self.out / JOURNAL).is_file():
            raise HoustonError(
                f"--out {self.out} holds no labels ({JOURNAL}); run `houston label masks` into it"
            )
        print(MaskLabels(self.out).tally().line())
