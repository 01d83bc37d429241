"""`houston demo`: one full HOUSTON handover headless in the simulator, told as it happens (each
phase event as a line) and then summed up: the scorer's verdict, what the controller saw, and
what the trial did."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping

import numpy as np

from houston.control.handover_events import HandoverEvent
from houston.control.methods import METHODS
from houston.control.needle_observer import Observer
from houston.core.bench import arm_side, other_arm
from houston.core.interfaces import Camera
from houston.server.eval.failure_mode import FAILURE_MODES
from houston.server.eval.trial import run_trial
from houston.server.recordings.writer import TrialRecorder
from houston.sim.configurations import StartConfiguration
from houston.sim.needle import needle_by_id
from houston.sim.world import SimWorld

__all__ = ["event_line", "run_demo"]

METHOD = "houston"
# What each phase's event says the arm does.
DOING = {
    "acquire": "looks for the needle (acquisition)",
    "present": "turns the needle toward the stereo camera (presentation)",
    "position": "moves the needle to the handover pose (positioning)",
    "grasp": "grasp:",
    "correct": "corrects its grasp along",
    "close": "closes its jaws on the needle",
    "release": "opens its jaws and lets go",
    "check": "checks the hold:",
    "failed": "FAILED:",
    "stopped": "stopped:",
}


def event_line(t_s: float, e: HandoverEvent) -> str:
    """One phase event as the demo prints it, at simulated time `t_s` (s)."""
    details = [f"step {e.iteration}"] if e.iteration else []
    if np.isfinite(e.update_size):
        unit = "mm" if e.phase == "correct" else "rad"
        size = 1000 * e.update_size if unit == "mm" else e.update_size
        details.append(f"update {size:.3g} {unit}")
    if e.inliers:
        details.append(f"{e.inliers} inliers")
    text = f"{e.arm} {DOING.get(e.phase, e.phase)} {e.text}".rstrip()
    return f"[{t_s:6.2f} s] {text}" + (f" ({', '.join(details)})" if details else "")


class _LiveEvents(TrialRecorder):
    """Hands each phase event to `say` as the trial runs (and records nothing)."""

    def __init__(self, say: Callable[[str], None]) -> None:
        super().__init__()
        self._say = say

    def wrap_cameras(self, cameras: Mapping[str, Camera]) -> dict[str, Camera]:
        return dict(cameras)

    def wrap_observer(self, observer: Observer) -> Observer:
        return observer

    def event(self, e: HandoverEvent) -> None:
        self._say(event_line(self.now_s, e))


def run_demo(
    world: SimWorld, config: int, giver: str, needle: int, seed: int, say: Callable[[str], None], since: float
) -> None:
    """Run the demo's trial on `world`, each line to `say` as it comes; `since`: the
    `time.perf_counter()` before the world was built, for the start-up's share of the time."""
    start = time.perf_counter()
    receiver = other_arm(giver)
    label = StartConfiguration.from_id(config).label()
    say(f"HOUSTON demo: configuration {config} ({label}), needle {needle}, {giver} -> {receiver}")
    outcome = run_trial(world, config, giver, METHOD, needle, seed, 1, _LiveEvents(say))
    wall_s = time.perf_counter() - start
    radius_mm = 1000 * needle_by_id(needle).radius_m
    if outcome.success:
        verdict = f"SUCCESS: {receiver} holds the needle"
    else:
        mode = outcome.failure_mode or "?"
        what = FAILURE_MODES.get(mode, "unknown")
        verdict = f"FAILURE: mode {mode} ({what}), in the {outcome.failure_phase} phase"
    perceived = "saw the handover succeed" if outcome.perceived_success else "saw it fail"
    say(f"{verdict} (scorer: ground truth); the controller {perceived}.")
    method = METHODS[METHOD]
    given, taken = arm_side(giver), arm_side(receiver)
    say(
        f"What it did: in start configuration {config} ({label}; seed {seed}), {giver} ({given} arm) "
        f"handed needle {needle} (radius {radius_mm:.2f} mm) to {receiver} ({taken} arm) with "
        f"method {method.label} ({method.description}). It took "
        f"{outcome.sim_s_per_handover:.2f} simulated s in {wall_s:.2f} wall s "
        f"({time.perf_counter() - since:.2f} wall s with the simulator's start-up)."
    )
