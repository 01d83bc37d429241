"""The controller's camera reads, timed on the rig's clock (`houston.core.clock`).

A timed read costs the camera's frame interval plus the perception latency. `TimedReads` gives the
controller's parts cameras that count the frame interval (`ClockedCamera`: a stereo pair's two
images are one frame) and wraps each observer in a `LatencyObserver` that counts the estimate's
latency once the estimate is made; the cameras a grasp correction reads also let its policy's
inference pass after each crop. So every read is counted once: the frame at the camera, the
latency where the work is done. The camera wrap, not the observer wrap, is what reaches the
grasp policies' crops, which read cameras directly; the observer wrap is what knows which
estimator ran (stereo RGB or depth) and can time it.

The rig's own cameras stay as they are: what else reads them (the console's live view, a
recorder) costs the controller no time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

from houston.control.needle_observer import Observer
from houston.core.clock import (
    Clock,
    ClockedCamera,
    ClockedDepthCamera,
    LatencyModel,
    camera_group,
    frame_clocks,
)
from houston.core.interfaces import Arm, Camera
from houston.core.needle_state import NeedleState
from houston.core.rig import Rig

__all__ = ["LatencyObserver", "TimedReads"]


class LatencyObserver:
    """An observer whose every estimate then lets the perception latency pass on a clock: the
    configured `latency_s`, or with `measured` the wall time the estimate took less the wall
    time of the camera reads inside it (`reads_wall_s()`, a running total)."""

    def __init__(
        self,
        observer: Observer,
        clock: Clock,
        latency_s: float,
        measured: bool = False,
        reads_wall_s: Callable[[], float] = lambda: 0.0,
    ) -> None:
        self.observer = observer
        self.radius_m = observer.radius_m
        self.clock = clock
        self.latency_s = latency_s
        self.measured = measured
        self._reads_wall_s = reads_wall_s

    def observe(self, holder: Arm) -> NeedleState:
        start, reads = time.perf_counter(), self._reads_wall_s()
        state = self.observer.observe(holder)
        if self.measured:
            spent = (time.perf_counter() - start) - (self._reads_wall_s() - reads)
            self.clock.elapse(max(spent, 0.0))
        else:
            self.clock.elapse(self.latency_s)
        return state


class TimedReads:
    """The looks of one controller on `clock`: a rig whose cameras (and depth) count frames, the
    cameras for a grasp correction (frames plus the policy's inference), and the observer wrap."""

    def __init__(self, rig: Rig, clock: Clock, latency: LatencyModel) -> None:
        self.clock, self.latency = clock, latency
        self.frames = frame_clocks(rig.bench, clock, rig.cameras)
        self.cameras: dict[str, Camera] = {
            name: ClockedCamera(camera, self.frames[camera_group(name)])
            for name, camera in rig.cameras.items()
        }
        self.correction_cameras: dict[str, Camera] = {
            name: ClockedCamera(camera, self.frames[camera_group(name)], latency.grasp_policy_s)
            for name, camera in rig.cameras.items()
        }
        depth = None if rig.depth is None else ClockedDepthCamera(rig.depth, self.frames["stereo"])
        self.rig = replace(rig, cameras=self.cameras, depth=depth)

    def reads_wall_s(self) -> float:
        """Wall time (s) the counted cameras spent reading so far."""
        return sum(f.read_wall_s for f in self.frames.values())

    def observer(self, observer: Observer, latency_s: float) -> LatencyObserver:
        """`observer` counting `latency_s` per estimate (or, measured, its own time)."""
        return LatencyObserver(observer, self.clock, latency_s, self.latency.measured, self.reads_wall_s)
