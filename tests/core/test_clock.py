"""The clock contract: the latency model, a robot's wall clock, and cameras that count a look's
frame interval once per synchronised frame."""

import time
from dataclasses import replace

import numpy as np
import pytest

from houston.core.bench import load_bench_config, parse_bench_config
from houston.core.clock import (
    DEFAULT_FRAME_RATE_HZ,
    Clock,
    ClockedCamera,
    ClockedDepthCamera,
    FrameClock,
    LatencyModel,
    WallClock,
    camera_group,
    frame_clocks,
    frame_interval_s,
)
from houston.core.errors import ConfigError
from houston.core.interfaces import Camera, CameraImage, CameraInfo, DepthImage, Roi
from houston.core.rig import Rig

BENCH = load_bench_config()


class ManualClock:
    """A clock that only moves when told to: now is the sum of what was elapsed."""

    def __init__(self) -> None:
        self.t = 0.0
        self.elapsed: list[float] = []

    def now_s(self) -> float:
        return self.t

    def elapse(self, duration_s: float) -> None:
        self.elapsed.append(duration_s)
        self.t += duration_s


class FakeCamera:
    def __init__(self, name: str) -> None:
        self.name = name
        self.reads = 0

    @property
    def info(self) -> CameraInfo:
        return CameraInfo(4, 4, np.eye(3), np.hstack([np.eye(3), np.zeros((3, 1))]), self.name)

    @property
    def T_world_camera(self) -> np.ndarray:
        return np.eye(4)

    def read(self, roi: Roi | None = None) -> CameraImage:
        self.reads += 1
        return CameraImage(np.zeros((4, 4, 3), np.uint8), 0.0, self.name, roi or Roi(0, 0, 4, 4))


class FakeDepth(FakeCamera):
    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        self.reads += 1
        return DepthImage(np.zeros((4, 4), np.float32), 0.0, self.name, roi or Roi(0, 0, 4, 4))


def test_the_default_latency_model_is_the_measured_perception_figures():
    model = LatencyModel()
    assert model.stereo_rgb_s == pytest.approx(0.0215 + 0.0013 + 0.0040)
    assert model.stereo_depth_s == pytest.approx(0.0040)
    assert model.grasp_policy_s > 0 and not model.measured


@pytest.mark.parametrize(
    "field, value",
    [
        ("segmentation_s", -0.001),
        ("ransac_s", float("nan")),
        ("triangulation_s", float("inf")),
        ("grasp_policy_s", "0.01"),
        ("segmentation_s", True),
        ("measured", 1),
    ],
)
def test_a_bad_latency_is_refused_naming_the_stage(field, value):
    with pytest.raises(ConfigError, match=rf"latency\.{field}"):
        LatencyModel(**{field: value})


def test_a_robots_clock_lets_nothing_pass_that_did_not_pass_already(monkeypatch):
    clock = WallClock()
    assert isinstance(clock, Clock)
    before = clock.now_s()

    def no_sleep(_seconds: float) -> None:
        raise AssertionError("WallClock.elapse slept")

    monkeypatch.setattr(time, "sleep", no_sleep)
    clock.elapse(30.0)  # the work it reports already took its time
    assert clock.now_s() >= before
    with pytest.raises(ValueError):
        clock.elapse(-1.0)


def test_frame_intervals_come_from_the_bench_with_a_default():
    assert frame_interval_s(BENCH, "stereo") == pytest.approx(1 / 30)
    assert frame_interval_s(BENCH, "overhead") == pytest.approx(1 / 30)
    assert frame_interval_s(BENCH, "side") == pytest.approx(1 / DEFAULT_FRAME_RATE_HZ)
    fast = replace(BENCH, stereo=replace(BENCH.stereo, frame_rate_hz=60.0))
    assert frame_interval_s(fast, "stereo") == pytest.approx(1 / 60)


def test_a_bench_without_a_frame_rate_gets_30_hz_and_a_bad_one_is_refused():
    import tomllib
    from importlib import resources

    data = tomllib.loads(resources.files("houston.core").joinpath("bench.toml").read_text())
    del data["cameras"]["stereo"]["frame_rate_hz"]
    assert parse_bench_config(data).stereo.frame_rate_hz == DEFAULT_FRAME_RATE_HZ
    data["cameras"]["overhead"]["frame_rate_hz"] = 0
    with pytest.raises(ConfigError, match=r"cameras\.overhead\.frame_rate_hz"):
        parse_bench_config(data)


def test_a_stereo_pair_read_costs_one_frame_interval_not_two():
    clock = ManualClock()
    frames = frame_clocks(BENCH, clock, {"stereo_left": 0, "stereo_right": 0, "overhead": 0})
    assert set(frames) == {"stereo", "overhead"}
    left = ClockedCamera(FakeCamera("stereo_left"), frames[camera_group("stereo_left")])
    right = ClockedCamera(FakeCamera("stereo_right"), frames[camera_group("stereo_right")])
    depth = ClockedDepthCamera(FakeDepth("stereo_depth"), frames["stereo"])
    interval = 1 / BENCH.stereo.frame_rate_hz
    left.read()
    right.read()
    depth.read_depth()  # the depth of the same frame
    assert clock.t == pytest.approx(interval)
    clock.elapse(0.02)  # the estimate
    right.read()
    left.read()
    assert clock.t == pytest.approx(2 * interval + 0.02)
    assert frames["stereo"].read_wall_s >= 0.0


def test_a_camera_feeding_a_policy_adds_the_inference_after_its_frame():
    clock = ManualClock()
    frames = frame_clocks(BENCH, clock, {"overhead": 0})
    camera = FakeCamera("overhead")
    crop = ClockedCamera(camera, frames["overhead"], after_read_s=0.012)
    image = crop.read(Roi(0, 0, 2, 2))
    assert image.roi == Roi(0, 0, 2, 2) and camera.reads == 1
    assert clock.elapsed == [pytest.approx(1 / 30), 0.012]
    crop.read()  # the next crop waits for the next frame
    assert clock.t == pytest.approx(2 * (1 / 30 + 0.012))
    assert crop.info.frame_id == "overhead" and crop.name == "overhead"
    assert isinstance(crop, Camera)


def test_a_frame_clock_refuses_a_bad_interval():
    with pytest.raises(ConfigError):
        FrameClock(ManualClock(), 0.0)


def test_a_rig_carries_no_clock_unless_given_one():
    rig = Rig({}, {}, BENCH)
    assert rig.clock is None
    assert replace(rig, clock=WallClock()).clock is not None
