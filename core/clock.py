"""Time as the controller spends it: a clock, the latency model of perception, and cameras that
count each look on the clock.

On a robot time passes by itself: a camera read waits for the next frame and perception takes
as long as it takes, so its clock (`WallClock`) has nothing to add. A simulator's time passes
only when it is stepped, so a look there has to be paid for: its clock (`houston.sim.clock.
SimClock`) steps the world for the duration it is given, arms settling and the needle falling
as they would meanwhile. The controller knows only this protocol; the rig carries the clock
(`houston.core.rig.Rig.clock`, None where looks are not counted).

A look costs a frame interval plus the perception latency, and each is counted in one place:

- the frame interval by the camera (`ClockedCamera`): a read waits one interval of its camera
  (1 / `CameraConfig.frame_rate_hz`), except that cameras of one synchronised group (the stereo
  pair, and the depth computed from it) deliver one frame at once: a read at the instant the
  group delivered a frame gets that frame and waits nothing, so a stereo pair costs one
  interval, not two;
- the latency by what does the work: the observer's estimate (segmentation, triangulation,
  RANSAC; `LatencyModel`), and a grasp policy's inference on its crop (which a camera whose
  reads feed a policy adds after each read, `after_read_s`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Protocol, TypeVar, runtime_checkable

from houston.core.bench import BenchConfig
from houston.core.errors import ConfigError
from houston.core.interfaces import (
    Camera,
    CameraImage,
    CameraWrapper,
    DepthCamera,
    DepthCameraWrapper,
    DepthImage,
    Roi,
)

__all__ = [
    "DEFAULT_FRAME_RATE_HZ",
    "Clock",
    "ClockedCamera",
    "ClockedDepthCamera",
    "FrameClock",
    "LatencyModel",
    "SteppedClock",
    "WallClock",
    "camera_group",
    "check_duration",
    "frame_clocks",
    "frame_interval_s",
]

T = TypeVar("T")

DEFAULT_FRAME_RATE_HZ = 30.0
"""Frames per second of a camera the bench does not describe (the dVRK setup's cameras)."""


@runtime_checkable
class Clock(Protocol):
    """The time the controller's work takes: `now_s` (s; only differences mean anything) and
    `elapse(duration_s)`, saying that work of that duration was done."""

    def now_s(self) -> float: ...

    def elapse(self, duration_s: float) -> None:
        """Let `duration_s` (>= 0) pass: nothing to do where time passes by itself; a simulator
        steps its world for that long."""
        ...


def check_duration(duration_s: float) -> float:
    """`duration_s` as a float; ValueError unless it is finite and >= 0."""
    d = float(duration_s)
    if not (math.isfinite(d) and d >= 0.0):
        raise ValueError(f"a duration must be finite and >= 0, got {duration_s!r}")
    return d


class SteppedClock:
    """A simulator's clock (`Clock`): its time passes only in whole physics steps of `dt_s` (s).
    `time_s()` is the simulator's time now; `advance(steps)` steps it that many physics steps.
    `elapse` rounds what is owed to the nearest number of steps and carries the remainder to the
    next, so `now_s` advances by exactly what was elapsed and the simulator's time stays within
    half a step of it, with no drift over many looks; a simulator whose time went back (a reset:
    a new trial) starts owing nothing."""

    def __init__(self, time_s: Callable[[], float], dt_s: float, advance: Callable[[int], object]) -> None:
        self._time_s, self._dt_s, self._advance = time_s, dt_s, advance
        self._owed_s = 0.0  # elapsed but not yet stepped: in [-dt/2, dt/2)
        self._seen_s = time_s()

    def _sync(self) -> float:
        now = self._time_s()
        if now < self._seen_s:
            self._owed_s = 0.0
        self._seen_s = now
        return now

    def now_s(self) -> float:
        return self._sync() + self._owed_s

    def elapse(self, duration_s: float) -> None:
        before = self._sync()
        self._owed_s += check_duration(duration_s)
        steps = math.floor(self._owed_s / self._dt_s + 0.5)
        if steps > 0:
            self._advance(steps)
            self._owed_s -= self._time_s() - before
        self._seen_s = self._time_s()


class WallClock:
    """A robot's clock: monotonic wall time. `elapse` does nothing, because the work it is told
    about already took its time in the wall clock (sleeping as well would count it twice)."""

    def now_s(self) -> float:
        return time.monotonic()

    def elapse(self, duration_s: float) -> None:
        check_duration(duration_s)


@dataclass(frozen=True)
class LatencyModel:
    """How long perception takes per stage (s), and whether the estimate's own wall time is
    used instead.

    The defaults are measured on this machine (2 CPU cores): `houston bench perception` gives,
    per 256×192 window pair, segmentation 21.5 ms, peaks + triangulation 1.3 ms and RANSAC
    4.0 ms (medians; issue 27's patch detector brought segmentation to 13-15 ms, and the
    configured figure stays, so that simulated times compare across runs); one vote of a grasp
    policy's ensemble of five on its crop takes about 12 ms on an otherwise idle machine
    (single votes vary widely with its load). A
    configured model is the default because it is deterministic: the same trial takes the
    same simulated time on any machine. `measured=True` uses the wall time each estimate took
    instead (the camera reads inside it left out: rendering is the simulator's cost, not a
    camera's); the grasp policies' inference keeps its configured figure either way.
    """

    segmentation_s: float = 0.0215
    triangulation_s: float = 0.0013
    ransac_s: float = 0.0040
    grasp_policy_s: float = 0.012
    measured: bool = False

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "measured":
                if not isinstance(value, bool):
                    raise ConfigError(f"latency.measured: must be true or false, got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ConfigError(f"latency.{f.name}: must be a number of seconds, got {value!r}")
            if not (math.isfinite(value) and value >= 0):
                raise ConfigError(f"latency.{f.name}: must be finite and >= 0 s, got {value!r}")

    @property
    def stereo_rgb_s(self) -> float:
        """One stereo RGB estimate: segmentation, then peaks and triangulation, then RANSAC."""
        return self.segmentation_s + self.triangulation_s + self.ransac_s

    @property
    def stereo_depth_s(self) -> float:
        """One estimate from the stereo camera's depth: RANSAC only (the camera's own matcher
        delivers depth with its frame, as a ZED does)."""
        return self.ransac_s


class FrameClock:
    """The frames of one synchronised camera group on a clock: a read waits one frame interval,
    unless the group delivered a frame at this very instant (the other camera of the pair), which
    it shares. It also sums the wall time the reads themselves took (`read_wall_s`)."""

    def __init__(self, clock: Clock, frame_interval_s: float) -> None:
        if not (math.isfinite(frame_interval_s) and frame_interval_s > 0):
            raise ConfigError(f"frame interval: must be positive, got {frame_interval_s!r}")
        self.clock = clock
        self.frame_interval_s = float(frame_interval_s)
        self.read_wall_s = 0.0
        self._frame_at: float | None = None

    def next_frame(self) -> None:
        """Wait for the frame a read gets now."""
        if self._frame_at is not None and self.clock.now_s() == self._frame_at:
            return
        self.clock.elapse(self.frame_interval_s)
        self._frame_at = self.clock.now_s()

    def read(self, read: Callable[[], T]) -> T:
        """`read()` (a camera read) once its frame has come, its wall time added to
        `read_wall_s`."""
        self.next_frame()
        start = time.perf_counter()
        result = read()
        self.read_wall_s += time.perf_counter() - start
        return result


def frame_interval_s(bench: BenchConfig, group: str) -> float:
    """A camera group's frame interval (s) from the bench: `stereo` or `overhead`; any other
    group runs at `DEFAULT_FRAME_RATE_HZ`."""
    configs = {"stereo": bench.stereo, "overhead": bench.overhead}
    rate = configs[group].frame_rate_hz if group in configs else DEFAULT_FRAME_RATE_HZ
    return 1.0 / rate


def camera_group(name: str) -> str:
    """The synchronised group of a rig camera: `stereo` for `stereo_left`, `stereo_right` (and
    the pair's depth), otherwise the camera's own name."""
    return "stereo" if name.startswith("stereo") else name


class ClockedCamera(CameraWrapper):
    """A camera whose reads are looks on a clock: each waits for its frame (`FrameClock`), then
    reads, then lets `after_read_s` pass (the inference that reads its images, where the camera
    feeds one); everything else passes through."""

    def __init__(self, camera: Camera, frames: FrameClock, after_read_s: float = 0.0) -> None:
        super().__init__(camera)
        self.frames = frames
        self.after_read_s = check_duration(after_read_s)

    def read(self, roi: Roi | None = None) -> CameraImage:
        image = self.frames.read(lambda: self._camera.read(roi))
        if self.after_read_s:
            self.frames.clock.elapse(self.after_read_s)
        return image


class ClockedDepthCamera(DepthCameraWrapper):
    """A depth camera whose reads wait for the frame of the group it belongs to (the stereo pair
    whose images it matches)."""

    def __init__(self, camera: DepthCamera, frames: FrameClock) -> None:
        super().__init__(camera)
        self.frames = frames

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        return self.frames.read(lambda: self._camera.read_depth(roi))


def frame_clocks(bench: BenchConfig, clock: Clock, names: Mapping[str, object]) -> dict[str, FrameClock]:
    """One `FrameClock` per camera group of the cameras `names` (and always `stereo`), at the
    bench's frame rates."""
    groups = {camera_group(name) for name in names} | {"stereo"}
    return {group: FrameClock(clock, frame_interval_s(bench, group)) for group in sorted(groups)}
