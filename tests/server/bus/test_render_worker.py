"""The render worker: a mirror world posed from a snapshot draws what the world itself draws."""

import threading

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.core.interfaces import Roi
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, msg_class
from houston.server.bus.keys import IMAGE, image_key
from houston.server.bus.render_worker import (
    RenderWorker,
    StreamDone,
    StreamJob,
    WindowDone,
    WindowJob,
    render_job,
)
from houston.server.bus.sim_node import render_roi
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def world():
    w = SimWorld(SimWorld().bench.with_camera_scale(0.25))
    w.reset(7, seed=3)
    w.step(200)  # the arms and jaw away from where a reset puts them
    yield w
    w.close()


def _moved(world: SimWorld) -> None:
    arm = world.arms["PSM2"]
    q = arm.q_true.copy()
    q[0] += 0.1
    world.teleport_arm("PSM2", q)
    arm.jaw.reset(np.array([0.3]))


def test_a_mirror_posed_from_a_snapshot_renders_the_same_pixels(world):
    _moved(world)
    mirror = SimWorld(world.bench)
    try:
        mirror.show(world.snapshot())
        for camera in ("stereo_left", "overhead"):
            ours, theirs = world.render(camera), mirror.render(camera)
            assert ours.needle_mask.sum() > 0
            np.testing.assert_array_equal(ours.rgb, theirs.rgb)
        np.testing.assert_allclose(mirror.T_world_needle(), world.T_world_needle(), atol=1e-9)
    finally:
        mirror.close()


def test_window_and_stream_jobs_encode_what_the_world_renders(world):
    mirror = SimWorld(world.bench)
    try:
        roi = Roi(20, 10, 64, 48)
        done = render_job(mirror, WindowJob(7, world.snapshot(), "stereo_right", roi))
        assert isinstance(done, WindowDone) and done.request_id == 7 and not done.error
        msg = decode(done.payload, IMAGE)
        np.testing.assert_array_equal(rc.rgb_from_image(msg), world.render("stereo_right", roi).rgb)
        assert rc.stamp_s(msg.header) == pytest.approx(world.time_s)
        bad = render_job(mirror, WindowJob(8, world.snapshot(), "nowhere", None))
        assert isinstance(bad, WindowDone) and bad.error and not bad.payload
        stream = render_job(mirror, StreamJob(world.snapshot(), ("overhead",), depth=False))
        assert isinstance(stream, StreamDone) and set(stream.payloads) == {image_key("overhead")}
    finally:
        mirror.close()


@pytest.mark.slow
def test_the_worker_process_answers_and_stops(world):
    got: list = []
    arrived = threading.Event()

    def on_done(done):
        got.append(done)
        arrived.set()

    worker = RenderWorker(world.bench, world.options, on_done, "test")
    try:
        assert worker.wait_ready(60)
        worker.submit(WindowJob(1, world.snapshot(), "overhead", Roi(0, 0, 32, 32)))
        assert arrived.wait(30)
        assert isinstance(got[0], WindowDone) and got[0].request_id == 1 and worker.in_flight == 0
    finally:
        worker.close()
    assert not worker.alive


def test_a_render_request_names_a_window_inside_the_image():
    Request = msg_class("houston_msgs/msg/RenderRequest")
    assert render_roi(Request(camera="overhead", u0=0, v0=0, width=0, height=0), 100, 80) is None
    assert render_roi(Request(camera="overhead", u0=10, v0=5, width=20, height=30), 100, 80) == Roi(
        10, 5, 20, 30
    )
    for u0, v0, w, h in ((90, 0, 20, 10), (0, 0, 0, 10), (0, 79, 10, 2)):
        with pytest.raises(HoustonError, match="outside"):
            render_roi(Request(camera="overhead", u0=u0, v0=v0, width=w, height=h), 100, 80)


def test_a_worker_draws_its_worlds_look():
    """A lab look travels to the worker with the options: its window is the world's own."""
    from houston.sim.look import LAB_A
    from houston.sim.world import SimOptions

    lab = SimWorld(SimWorld().bench.with_camera_scale(0.25), SimOptions(look=LAB_A))
    lab.reset(7, seed=3)
    got: list = []
    arrived = threading.Event()

    def on_done(done) -> None:
        got.append(done)
        arrived.set()

    roi = Roi(100, 60, 48, 32)
    worker = RenderWorker(lab.bench, lab.options, on_done, "lab")
    try:
        assert worker.wait_ready(60)
        worker.submit(WindowJob(1, lab.snapshot(), "stereo_left", roi))
        assert arrived.wait(60)
    finally:
        worker.close()
    rgb = rc.rgb_from_image(decode(got[0].payload, IMAGE))
    np.testing.assert_array_equal(rgb, lab.render("stereo_left", roi).rgb)
    lab.close()
