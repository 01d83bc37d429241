"""`houston handover`: one headless trial (or N in a row) in the simulator, scored after the fact.

The controller sees only the arm and camera interfaces; the scorer reads ground truth: who
holds the needle, and at the moment the receiver closes, how far its jaws are from the wire
along world x and y — which names the failure mode: P (presentation: the needle was not
presented for a grasp), X or Y (grasp positioning along that axis).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np

from houston.control.depth_observer import DepthNeedleObserver
from houston.control.grasp_policy import LearnedCorrection, SharedCorrection
from houston.control.handover import GraspCorrection, HandoverEvent, OpenLoop
from houston.control.needle_observer import NeedleObserver, Observer
from houston.core.errors import ConfigError
from houston.core.interfaces import Camera
from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, shipped_weights
from houston.server.runs.recording import TrialRecorder
from houston.server.runs.rig import sim_cameras, sim_handover_controller, sim_observer
from houston.sim.configurations import DEFAULT_GRIP_DEPTH_M
from houston.sim.stereo_depth import StereoDepthCamera
from houston.sim.world import SimWorld

Cameras = dict[str, Camera]


def _rgb(world: SimWorld, cameras: Cameras) -> Observer:
    return sim_observer(world, cameras)


def _rgb_no_sim(world: SimWorld, cameras: Cameras) -> Observer:
    return sim_observer(world, cameras, Segmenter(shipped_weights(NO_SIM_WEIGHTS)))


def _depth(world: SimWorld, cameras: Cameras) -> Observer:
    left, right = cameras["stereo_left"], cameras["stereo_right"]
    return DepthNeedleObserver(left, right, StereoDepthCamera(left, right), world.needle.radius_m)


def _learned(cameras: Cameras) -> GraspCorrection:
    return LearnedCorrection.shipped(cameras)


def _shared(cameras: Cameras) -> GraspCorrection:
    return SharedCorrection.shipped(cameras)


@dataclass(frozen=True)
class Method:
    """A named method: how it sees the needle to present and position it, and how it corrects
    the grasp. Whether the receiver holds the needle is always checked with stereo RGB."""

    description: str
    observer: Callable[[SimWorld, Cameras], Observer]
    correction: Callable[[Cameras], GraspCorrection]


METHODS: dict[str, Method] = {
    "houston": Method("stereo RGB perception, learned pi_x then pi_y", _rgb, _learned),
    "open_loop": Method(
        "stereo RGB perception, geometry + IK, no correction", _rgb, lambda cameras: OpenLoop()
    ),
    "shared_xy": Method("stereo RGB perception, one network for both axes", _rgb, _shared),
    "no_sim_data": Method(
        "segmentation trained without the floating set, learned pi_x, pi_y", _rgb_no_sim, _learned
    ),
    "depth_based": Method("presentation from stereo depth, learned pi_x, pi_y", _depth, _learned),
}


@dataclass(frozen=True)
class TrialOutcome:
    """A trial as the scorer sees it."""

    config_id: int
    giver: str
    method: str
    handovers: int
    success: bool
    failure_mode: str | None
    failure_phase: str | None
    perceived_success: bool
    sim_s_per_handover: float
    phase_s: dict[str, float] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "events"}


def jaw_offset_from_wire(world: SimWorld, arm: str) -> np.ndarray:
    """Ground truth: world vector (3,) from the nearest wire point to the middle of the jaws."""
    T = world.T_world_tool_true(arm)
    jaw = T[:3, 3] + T[:3, 2] * DEFAULT_GRIP_DEPTH_M
    wire = world.needle_points_world()
    return jaw - wire[int(np.argmin(np.linalg.norm(wire - jaw, axis=1)))]


def run_trial(
    world: SimWorld,
    config_id: int,
    giver: str,
    method: str,
    needle_id: int = 1,
    seed: int = 0,
    repeat: int = 1,
    recorder: TrialRecorder | None = None,
) -> TrialOutcome:
    """Reset and run up to `repeat` handovers with a named method."""
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; expected one of {sorted(METHODS)}")
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)
    cameras: dict[str, Camera] = dict(sim_cameras(world))
    if recorder is not None:
        cameras = recorder.wrap_cameras(cameras)
    spec = METHODS[method]
    observer = spec.observer(world, cameras)
    hold_observer = observer if isinstance(observer, NeedleObserver) else sim_observer(world, cameras)
    if recorder is not None:
        observer, hold_observer = recorder.wrap_observer(observer), recorder.wrap_observer(hold_observer)
    offsets: list[np.ndarray] = []
    log: list[str] = []
    phase_s: dict[str, float] = {}
    last = ["start", 0.0]

    def on_event(e: HandoverEvent) -> None:
        log.append(f"{world.time_s:7.2f} s {e.arm} {e.phase} {e.text}".rstrip())
        phase_s[str(last[0])] = round(phase_s.get(str(last[0]), 0.0) + world.time_s - float(last[1]), 3)
        last[:] = [e.phase, world.time_s]
        if e.phase == "close":
            offsets.append(jaw_offset_from_wire(world, e.arm))
        if recorder is not None:
            recorder.event(e)

    controller = sim_handover_controller(world, observer, spec.correction(cameras), on_event, hold_observer)
    if recorder is not None:
        recorder.attach(world, controller.arms)
    done, current, mode, phase, perceived = 0, giver, None, None, True
    for _ in range(repeat):
        n_offsets = len(offsets)
        receiver = next(n for n in world.arms if n != current)
        result = controller.handover(current)
        truly = tuple(world.holders) == (receiver,)
        if not truly:
            phase = result.phase
            if len(offsets) == n_offsets:
                mode = "P"
            else:
                dx, dy = np.abs(offsets[-1][:2])
                mode = "X" if dx >= dy else "Y"
            perceived = result.success
            break
        done += 1
        perceived = result.success
        if not result.success:
            break
        current = receiver
    return TrialOutcome(
        config_id,
        giver,
        method,
        done,
        done == repeat,
        mode,
        phase,
        perceived,
        world.time_s / max(done, 1),
        phase_s,
        log,
    )
