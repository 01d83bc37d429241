"""The methods registry and the one builder of a handover controller.

A method is how the controller sees the needle to present and position it (its observer), how
it corrects the grasp, and whether it verifies the grasp before the giver opens (`verified`:
`HandoverConfig.verify`); whether the receiver holds the needle is always checked from the jaw
angle and stereo RGB (`houston.control.grasp_check`). The CLI's choices, the trial runner, the
report's labels and the console's picker all read `METHODS`; the console, the runner and
demonstration collection all call `build_controller`.

Where the rig has a clock, `build_controller` counts every look of the controller on it
(`houston.control.timed_reads`): the camera's frame interval at each read, the perception latency
(`houston.core.clock.LatencyModel`) after each estimate and after each grasp-policy crop.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from houston.control.depth_observer import DepthNeedleObserver
from houston.control.grasp_correction import GraspCorrection, OpenLoop
from houston.control.handover import HandoverController
from houston.control.handover_config import HandoverConfig, VerifyConfig
from houston.control.handover_events import HandoverEvent
from houston.control.needle_observer import NeedleObserver, Observer
from houston.control.timed_reads import TimedReads
from houston.core.clock import LatencyModel
from houston.core.corrected_arm import corrected_arms
from houston.core.errors import ConfigError
from houston.core.interfaces import Camera
from houston.core.joint_correction import JointCorrections, shipped_correction_path
from houston.core.rig import Rig

__all__ = [
    "METHODS",
    "METHOD_NAMES",
    "SHIPPED",
    "Method",
    "MethodName",
    "WeightSet",
    "build_controller",
    "method",
    "rgb_observer",
]

# The networks' modules import onnxruntime and open their models: they are imported when a
# method is built, so reading the registry (the CLI's choices) stays fast.


@dataclass(frozen=True)
class WeightSet:
    """The weights a method runs where they are not the shipped ones (a lab's, after its own
    fine-tuning and demonstrations): the segmentation network, the No-Sim-Data one, and the
    folder of grasp-policy ensembles (`houston train grasp --out`); none: the shipped one."""

    segmentation: Path | None = None
    """segmentation weights (.pt) of the stereo RGB methods, e.g. a lab's fine-tuned; none: the shipped"""
    segmentation_no_sim: Path | None = None
    """segmentation weights (.pt) of No Sim Data, e.g. trained on a lab's labels alone; none: the shipped"""
    grasp: Path | None = None
    """folder of grasp-policy ensembles (`houston train grasp --out`), e.g. a lab's; none: the shipped"""
    correction: Path | None = None
    """joint correction JSON for the compensated methods (`houston calibrate --correction`); none: shipped"""

    def __post_init__(self) -> None:
        for name, path in (
            ("segmentation", self.segmentation),
            ("segmentation-no-sim", self.segmentation_no_sim),
            ("correction", self.correction),
        ):
            if path is not None and not Path(path).is_file():
                raise ConfigError(f"--{name} {path} does not exist")
        if self.grasp is not None and not Path(self.grasp).is_dir():
            raise ConfigError(f"--grasp {self.grasp} is not a folder of grasp policies")

    def to_json(self) -> dict[str, str | None]:
        return {k: None if v is None else str(v) for k, v in vars(self).items()}


SHIPPED = WeightSet()

ObserverFactory = Callable[[Rig, float, WeightSet], Observer]
CorrectionFactory = Callable[[Mapping[str, Camera], WeightSet], GraspCorrection]


def rgb_observer(
    rig: Rig, radius_m: float, weights: WeightSet = SHIPPED, no_sim: bool = False
) -> NeedleObserver:
    """The stereo RGB observer on the rig's pair with the segmentation weights of `weights`
    (the No-Sim-Data ones if `no_sim`; the shipped ones where it names none) behind the shipped
    patch detector."""
    from houston.perception.coarse_fine import detected_segmenter
    from houston.perception.estimator import StereoNeedleEstimator
    from houston.perception.segnet import DEFAULT_WEIGHTS, NO_SIM_WEIGHTS, segmenter_at, shipped_segmenter

    chosen = weights.segmentation_no_sim if no_sim else weights.segmentation
    segmenter = (
        shipped_segmenter(NO_SIM_WEIGHTS if no_sim else DEFAULT_WEIGHTS)
        if chosen is None
        else segmenter_at(Path(chosen))
    )
    estimator = StereoNeedleEstimator(detected_segmenter(segmenter))
    return NeedleObserver(rig.cameras["stereo_left"], rig.cameras["stereo_right"], estimator, radius_m)


def _rgb(rig: Rig, radius_m: float, weights: WeightSet) -> Observer:
    return rgb_observer(rig, radius_m, weights)


def _rgb_no_sim(rig: Rig, radius_m: float, weights: WeightSet) -> Observer:
    return rgb_observer(rig, radius_m, weights, no_sim=True)


def _depth(rig: Rig, radius_m: float, weights: WeightSet) -> Observer:
    if rig.depth is None:
        raise ConfigError("method depth_based needs a depth camera; this rig has none")
    left, right = rig.cameras["stereo_left"], rig.cameras["stereo_right"]
    return DepthNeedleObserver(left, right, rig.depth, radius_m)


def _open_loop(cameras: Mapping[str, Camera], weights: WeightSet) -> GraspCorrection:
    return OpenLoop()


def _learned(cameras: Mapping[str, Camera], weights: WeightSet) -> GraspCorrection:
    from houston.control.grasp_policy import LearnedCorrection

    return LearnedCorrection.shipped(cameras, folder=weights.grasp)


def _shared(cameras: Mapping[str, Camera], weights: WeightSet) -> GraspCorrection:
    from houston.control.grasp_policy import SharedCorrection

    return SharedCorrection.shipped(cameras, folder=weights.grasp)


@dataclass(frozen=True)
class Method:
    """A named method: its report label, a one-line description, its parts, whether it
    verifies the grasp (`houston.control.handover_config.VerifyConfig`) and whether its arms
    are seen and driven through the joint correction (`houston.core.corrected_arm`)."""

    name: str
    label: str
    description: str
    observer: ObserverFactory
    correction: CorrectionFactory
    verified: bool = False
    compensated: bool = False


METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "houston",
            "HOUSTON",
            "stereo RGB perception, learned pi_x then pi_y",
            _rgb,
            _learned,
        ),
        Method(
            "houston_verified",
            "HOUSTON verified",
            "HOUSTON, and the grasp verified (jaw angle and perception) before the giver opens:"
            " up to 4 closes, a lost needle acquired again",
            _rgb,
            _learned,
            verified=True,
        ),
        Method(
            "open_loop",
            "Open Loop",
            "stereo RGB perception, geometry + IK, no correction",
            _rgb,
            _open_loop,
        ),
        Method(
            "shared_xy",
            "Shared (x, y) Grasp Policy",
            "stereo RGB perception, one network for both axes",
            _rgb,
            _shared,
        ),
        Method(
            "no_sim_data",
            "No Sim Data",
            "segmentation trained without the floating set, learned pi_x, pi_y",
            _rgb_no_sim,
            _learned,
        ),
        Method(
            "depth_based",
            "Depth-Based Presentation",
            "presentation from stereo depth, learned pi_x, pi_y",
            _depth,
            _learned,
        ),
        Method(
            "houston_compensated",
            "HOUSTON, compensated",
            "HOUSTON with the arms' joints corrected for the cable error (houston calibrate --correction)",
            _rgb,
            _learned,
            compensated=True,
        ),
        Method(
            "open_loop_compensated",
            "Open Loop, compensated",
            "Open Loop with the arms' joints corrected for the cable error (houston calibrate --correction)",
            _rgb,
            _open_loop,
            compensated=True,
        ),
    )
}
METHOD_NAMES: tuple[str, ...] = tuple(METHODS)
# The names as a type (the CLI's choices, checked by tyro), built from the registry, so a new
# method is offered at once.
MethodName = Literal[METHOD_NAMES]  # type: ignore[valid-type]


def method(name: str) -> Method:
    """The registered method `name`; ConfigError naming the choices otherwise."""
    if name not in METHODS:
        raise ConfigError(f"unknown method {name!r}; expected one of {', '.join(METHOD_NAMES)}")
    return METHODS[name]


ObserverWrap = Callable[[Observer], Observer]


def build_controller(
    rig: Rig,
    method_name: str,
    radius_m: float,
    *,
    config: HandoverConfig | None = None,
    on_event: Callable[[HandoverEvent], None] | None = None,
    wrap_observer: ObserverWrap | None = None,
    correction: GraspCorrection | None = None,
    latency: LatencyModel | None = None,
    weights: WeightSet = SHIPPED,
) -> HandoverController:
    """The handover controller of method `method_name` on the rig's arms and cameras, for a
    needle of radius `radius_m`; `wrap_observer` (a recorder's, a console's tap) sees every
    estimate, the hold check's included; `correction` replaces the method's (experiments; it
    reads the cameras it was built with, so its crops are counted only if those count them).
    With a clock on the rig, every look costs time on it: a frame interval per read and the
    perception latency of `latency` (default `LatencyModel()`) per estimate and per crop. The
    networks are `weights`' (default: the shipped ones)."""
    spec = method(method_name)
    config = config or HandoverConfig()
    if spec.verified and config.verify is None:
        config = replace(config, verify=VerifyConfig())
    timed = None if rig.clock is None else TimedReads(rig, rig.clock, latency or LatencyModel())
    seen = rig if timed is None else timed.rig
    observer = spec.observer(seen, radius_m, weights)
    hold_observer: Observer = (
        observer if isinstance(observer, NeedleObserver) else rgb_observer(seen, radius_m, weights)
    )
    if timed is not None:
        counted = timed.observer(hold_observer, timed.latency.stereo_rgb_s)
        if observer is hold_observer:
            observer = counted
        else:
            depth = isinstance(observer, DepthNeedleObserver)
            observer = timed.observer(
                observer, timed.latency.stereo_depth_s if depth else timed.latency.stereo_rgb_s
            )
        hold_observer = counted
    if wrap_observer is not None:
        observer, hold_observer = wrap_observer(observer), wrap_observer(hold_observer)
    arms = rig.arms
    if spec.compensated:
        arms = corrected_arms(
            rig.arms, JointCorrections.load(weights.correction or shipped_correction_path()), rig.kinematics
        )
    return HandoverController(
        arms,
        rig.home_jp(),
        observer,
        rig.kinematics,
        np.array(rig.bench.world.workspace_center_m),
        rig.cameras["stereo_left"].T_world_camera[:3, 3],
        correction or spec.correction(rig.cameras if timed is None else timed.correction_cameras, weights),
        config,
        on_event=on_event,
        hold_observer=hold_observer,
    )
