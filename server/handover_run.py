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

from houston.control.errors import ConfigError
from houston.control.handover import GraspCorrection, HandoverEvent, OpenLoop
from houston.sim.configurations import DEFAULT_GRIP_DEPTH_M
from houston.sim.controller_rig import sim_cameras, sim_handover_controller, sim_observer
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld


def _learned(cameras: dict[str, SimCamera]) -> GraspCorrection:
    from houston.control.grasp_policy import LearnedCorrection

    return LearnedCorrection.shipped(cameras)  # type: ignore[arg-type]


METHODS: dict[str, Callable[[dict[str, SimCamera]], GraspCorrection]] = {
    "houston": _learned,
    "open_loop": lambda cameras: OpenLoop(),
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
) -> TrialOutcome:
    """Reset and run up to `repeat` handovers with a named method."""
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; expected one of {sorted(METHODS)}")
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)
    cameras = sim_cameras(world)
    observer = sim_observer(world, cameras)
    offsets: list[np.ndarray] = []
    log: list[str] = []

    def on_event(e: HandoverEvent) -> None:
        log.append(f"{world.time_s:7.2f} s {e.arm} {e.phase} {e.text}".rstrip())
        if e.phase == "close":
            offsets.append(jaw_offset_from_wire(world, e.arm))

    controller = sim_handover_controller(world, observer, METHODS[method](cameras), on_event)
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
        log,
    )
