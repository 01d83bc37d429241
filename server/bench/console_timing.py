"""Where the wall time of a console handover goes, for `houston bench console`: the phases the
console reported (polled), and within each the time the control thread spent waiting for arm
motions (simulated time passing at the node's pace, and the bus round trips of the commands),
reading cameras (a window rendered by the node and sent back over the bus), in ONNX inference
(segmentation and the grasp policies' votes), and the rest (planning, RANSAC, the controller's
own Python, and waiting for a core).

Arm and camera calls are timed by wrappers around the bus rig's arms and cameras; ONNX inference
by wrapping `onnxruntime.InferenceSession.run` in this process while a bench runs.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from houston.core.interfaces import ArmWrapper, CameraImage, CameraWrapper, CommandResult, Roi
from houston.core.rig import Rig

__all__ = [
    "CATEGORIES",
    "OTHER",
    "PhaseTime",
    "Timeline",
    "breakdown",
    "merged",
    "onnx_timed",
    "timed_rig",
]

MOTION, CAMERA, ONNX = "arm motion", "camera reads", "ONNX inference"
OTHER = "other"
CATEGORIES = (MOTION, CAMERA, ONNX, OTHER)


@dataclass
class Timeline:
    """Spans (category, start, end) of the control thread's calls (monotonic s), and the phases
    (name, start) the console reported, in order."""

    spans: list[tuple[str, float, float]] = field(default_factory=list)
    phases: list[tuple[str, float]] = field(default_factory=list)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def add(self, category: str, start: float, end: float) -> None:
        with self._lock:
            self.spans.append((category, start, end))

    def phase(self, name: str, at: float) -> None:
        """Phase `name` from `at` on (a repeat of the current phase is ignored)."""
        with self._lock:
            if not self.phases or self.phases[-1][0] != name:
                self.phases.append((name, at))

    def timed(self, category: str, call: Callable[[], Any]) -> Any:
        start = time.monotonic()
        try:
            return call()
        finally:
            self.add(category, start, time.monotonic())


class _TimedArm(ArmWrapper):
    """An arm whose commands and waits are timed as arm motion."""

    def __init__(self, arm: Any, timeline: Timeline) -> None:
        super().__init__(arm)
        self._timeline = timeline

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._timeline.timed(MOTION, lambda: self._arm.servo_jp(q))

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._timeline.timed(MOTION, lambda: self._arm.move_jp(q))

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._timeline.timed(MOTION, lambda: self._arm.servo_cp(T_world_tool))

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._timeline.timed(MOTION, lambda: self._arm.move_cp(T_world_tool))

    def jaw_move(self, angle_rad: float) -> CommandResult:
        return self._timeline.timed(MOTION, lambda: self._arm.jaw_move(angle_rad))

    def wait(self, timeout_s: float = 10.0) -> bool:
        return self._timeline.timed(MOTION, lambda: self._arm.wait(timeout_s))


class _TimedCamera(CameraWrapper):
    """A camera whose reads are timed."""

    def __init__(self, camera: Any, timeline: Timeline) -> None:
        super().__init__(camera)
        self._timeline = timeline

    def read(self, roi: Roi | None = None) -> CameraImage:
        return self._timeline.timed(CAMERA, lambda: self._camera.read(roi))


def timed_rig(rig: Rig, timeline: Timeline) -> Rig:
    """`rig` with its arms and cameras timed into `timeline` (the depth camera and the
    simulator's services as they are)."""
    return replace(
        rig,
        arms={name: _TimedArm(arm, timeline) for name, arm in rig.arms.items()},
        cameras={name: _TimedCamera(camera, timeline) for name, camera in rig.cameras.items()},
    )


@contextmanager
def onnx_timed(timeline: Timeline) -> Iterator[None]:
    """Every ONNX inference in this process timed into `timeline` while inside."""
    import onnxruntime

    run = onnxruntime.InferenceSession.run

    def timed_run(session: Any, *args: Any, **kwargs: Any) -> Any:
        return timeline.timed(ONNX, lambda: run(session, *args, **kwargs))

    onnxruntime.InferenceSession.run = timed_run  # a bench's tap, undone below
    try:
        yield
    finally:
        onnxruntime.InferenceSession.run = run


@dataclass(frozen=True)
class PhaseTime:
    """One phase's wall time (s) and its seconds per category (`CATEGORIES`, other last)."""

    phase: str
    wall_s: float
    seconds: dict[str, float]


def _overlap(spans: list[tuple[str, float, float]], category: str, start: float, end: float) -> float:
    return sum(max(0.0, min(b, end) - max(a, start)) for c, a, b in spans if c == category)


def breakdown(timeline: Timeline, start: float, end: float) -> list[PhaseTime]:
    """The handover between `start` and `end` (monotonic s) phase by phase: each phase's wall
    time and how much of it each category took (calls nested in another category's, such as an
    inference inside a camera read, are not: the control thread makes them one after another)."""
    with timeline._lock:
        spans = list(timeline.spans)
        phases = [(name, max(at, start)) for name, at in timeline.phases if at < end]
    if not phases or phases[0][1] > start:
        phases.insert(0, ("start", start))
    out: list[PhaseTime] = []
    bounds = [at for _, at in phases[1:]] + [end]
    for (name, a), b in zip(phases, bounds, strict=True):
        if b <= a:
            continue
        seconds = {c: _overlap(spans, c, a, b) for c in (MOTION, CAMERA, ONNX)}
        seconds[OTHER] = max(0.0, (b - a) - sum(seconds.values()))
        out.append(PhaseTime(name, b - a, seconds))
    return out


def merged(phases: list[PhaseTime]) -> list[PhaseTime]:
    """Phases of the same name summed, in the order they first came."""
    by_name: dict[str, PhaseTime] = {}
    for p in phases:
        if p.phase in by_name:
            q = by_name[p.phase]
            by_name[p.phase] = PhaseTime(
                p.phase, q.wall_s + p.wall_s, {c: q.seconds[c] + p.seconds[c] for c in CATEGORIES}
            )
        else:
            by_name[p.phase] = p
    return list(by_name.values())
