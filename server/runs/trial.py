"""`houston handover`: one headless trial (or N in a row) in the simulator, scored after the fact.

The controller sees only the arm and camera interfaces; the scorer reads ground truth: who
holds the needle, and at the moment the receiver closes, how far its jaws are from the wire
along world x and y — which names the failure mode: P (presentation: the needle was not
presented for a grasp), X or Y (grasp positioning along that axis).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from houston.control.handover import HandoverEvent
from houston.control.methods import build_controller, method
from houston.core.bench import other_arm
from houston.core.dh import LND_JAW
from houston.server.runs.recording import TrialRecorder
from houston.sim.rig import sim_rig
from houston.sim.scorer import Scorer
from houston.sim.sim_control import InProcessSimControl
from houston.sim.world import SimWorld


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
    jaw = T[:3, 3] + T[:3, 2] * LND_JAW.grip_depth_m
    wire = world.needle_points_world()
    return jaw - wire[int(np.argmin(np.linalg.norm(wire - jaw, axis=1)))]


def run_trial(
    world: SimWorld,
    config_id: int,
    giver: str,
    method_name: str,
    needle_id: int = 1,
    seed: int = 0,
    repeat: int = 1,
    recorder: TrialRecorder | None = None,
) -> TrialOutcome:
    """Reset and run up to `repeat` handovers with a named method."""
    method(method_name)
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)
    wrap = None if recorder is None else recorder.wrap_cameras
    rig = sim_rig(world, wrap)
    scorer = Scorer(InProcessSimControl(world))
    offsets: list[np.ndarray] = []
    log: list[str] = []
    phase_s: dict[str, float] = {}
    last_phase, last_t = "start", 0.0

    def on_event(e: HandoverEvent) -> None:
        nonlocal last_phase, last_t
        log.append(f"{world.time_s:7.2f} s {e.arm} {e.phase} {e.text}".rstrip())
        phase_s[last_phase] = round(phase_s.get(last_phase, 0.0) + world.time_s - last_t, 3)
        last_phase, last_t = e.phase, world.time_s
        if e.phase == "close":
            offsets.append(jaw_offset_from_wire(world, e.arm))
        if recorder is not None:
            recorder.event(e)

    controller = build_controller(
        rig,
        method_name,
        world.needle.radius_m,
        on_event=on_event,
        wrap_observer=None if recorder is None else recorder.wrap_observer,
    )
    if recorder is not None:
        recorder.attach(world, controller.arms)
    done, current, mode, phase, perceived = 0, giver, None, None, True
    for _ in range(repeat):
        n_offsets = len(offsets)
        receiver = other_arm(current)
        result = controller.handover(current)
        truly = scorer.verdict(receiver).success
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
        method_name,
        done,
        done == repeat,
        mode,
        phase,
        perceived,
        world.time_s / max(done, 1),
        phase_s,
        log,
    )
