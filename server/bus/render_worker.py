"""The simulator node's cameras, rendered in a worker process.

pybullet holds the interpreter lock while it renders (a 1280x720 frame takes about 0.3 s on this
bench's CPUs), so rendering in the node's process would stall its arm state. A worker process
keeps a mirror `SimWorld` posed from each job's `SceneSnapshot` and returns CDR-encoded images,
ready to put on the bus. The node keeps at most one stream job in flight, so a slow render drops
frames instead of queueing stale ones; window jobs (the controller's reads) are answered in order.
"""

from __future__ import annotations

import logging
import socket
import subprocess
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from houston.core.bench import BenchConfig
from houston.core.interfaces import Roi
from houston.core.threads import one_blas_thread
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import encode
from houston.server.bus.keys import STEREO_DEPTH, image_key
from houston.sim.stereo_depth import stereo_depth
from houston.sim.world import SceneSnapshot, SimOptions, SimWorld

__all__ = [
    "WORKER_EXIT_S",
    "Done",
    "Job",
    "RenderWorker",
    "StreamDone",
    "StreamJob",
    "WindowDone",
    "WindowJob",
    "render_job",
    "worker_main",
]

log = logging.getLogger(__name__)

# How long (s) a worker gets to exit by itself before it is terminated.
WORKER_EXIT_S = 0.5


@dataclass(frozen=True)
class WindowJob:
    """Render window `roi` (None: the whole image) of `camera` as `snapshot` shows the scene."""

    request_id: int
    snapshot: SceneSnapshot
    camera: str
    roi: Roi | None


@dataclass(frozen=True)
class StreamJob:
    """Render the full images of `cameras` (and the stereo depth if `depth`) for publication."""

    snapshot: SceneSnapshot
    cameras: tuple[str, ...]
    depth: bool


@dataclass(frozen=True)
class WindowDone:
    """A window job's CDR sensor_msgs/Image, or the reason it failed."""

    request_id: int
    payload: bytes
    error: str = ""


@dataclass(frozen=True)
class StreamDone:
    """A stream job's CDR images by bus key."""

    payloads: dict[str, bytes]


Job = WindowJob | StreamJob
Done = WindowDone | StreamDone


def render_job(world: SimWorld, job: Job) -> Done:
    """Do one job in `world` (posed from the job's snapshot)."""
    world.show(job.snapshot)
    t = job.snapshot.time_s
    if isinstance(job, WindowJob):
        try:
            frame = world.render(job.camera, job.roi)
        except Exception as exc:  # a bad window must not kill the worker
            return WindowDone(job.request_id, b"", f"{type(exc).__name__}: {exc}")
        info = world.cameras[job.camera].info
        return WindowDone(job.request_id, encode(rc.image_msg(frame.rgb, t, info.frame_id)))
    payloads: dict[str, bytes] = {}
    for camera in job.cameras:
        frame = world.render(camera)
        payloads[image_key(camera)] = encode(rc.image_msg(frame.rgb, t, world.cameras[camera].info.frame_id))
    if job.depth:
        # The camera's own depth is block matching on the pair, as a ZED computes it.
        info = world.cameras["stereo_left"].info
        payloads[STEREO_DEPTH.name] = encode(rc.depth_image_msg(stereo_depth(world), t, info.frame_id))
    return StreamDone(payloads)


def worker_main(fd: int) -> None:
    """The worker process: its end of the node's socket pair is file descriptor `fd`; the first
    message is the (bench, options) to build the mirror world from, then jobs until None."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node stops its workers itself
    one_blas_thread()
    conn = Connection(fd)
    bench, options = conn.recv()
    world = SimWorld(bench, options)
    conn.send(None)  # ready
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            break
        if job is None:
            break
        try:
            conn.send(render_job(world, job))
        except (BrokenPipeError, OSError):  # the node went away
            break
    world.close()


class RenderWorker:
    """One render process; `on_done` is called on a reader thread with each finished job."""

    def __init__(
        self, bench: BenchConfig, options: SimOptions, on_done: Callable[[Done], None], name: str = "render"
    ) -> None:
        # A fresh interpreter that imports only this module (never a fork of a process holding a
        # zenoh session, nor a re-import of the node's own main module and all it loads).
        ours, theirs = socket.socketpair()
        code = f"from houston.server.bus.render_worker import worker_main; worker_main({theirs.fileno()})"
        self._process = subprocess.Popen(
            [sys.executable, "-c", code], pass_fds=(theirs.fileno(),), stdin=subprocess.DEVNULL
        )
        theirs.close()
        self._conn = Connection(ours.detach())
        self._conn.send((bench, options))
        self._on_done = on_done
        self._send_lock = threading.Lock()
        self._in_flight = 0
        self._ready = threading.Event()
        self._reader = threading.Thread(target=self._read, name=f"houston-{name}-reader", daemon=True)
        self._reader.start()

    @property
    def in_flight(self) -> int:
        """Jobs sent and not yet done."""
        return self._in_flight

    def wait_ready(self, timeout_s: float) -> bool:
        """Block until the worker has built its world; False on timeout."""
        return self._ready.wait(timeout_s)

    def submit(self, job: Job) -> None:
        """Send a job (returns at once)."""
        with self._send_lock:
            self._in_flight += 1
            self._conn.send(job)

    def _read(self) -> None:
        while True:
            try:
                done: Any = self._conn.recv()
            except (EOFError, OSError):
                return
            if done is None:
                self._ready.set()
                continue
            with self._send_lock:
                self._in_flight -= 1
            try:
                self._on_done(done)
            except Exception:  # a failing publisher must not stop the reader
                log.exception("render result handler failed")

    @property
    def alive(self) -> bool:
        return self._process.poll() is None

    def request_stop(self) -> None:
        """Ask the worker to exit after its current job (returns at once)."""
        try:
            with self._send_lock:
                self._conn.send(None)
        except (OSError, ValueError):
            pass

    def close(self) -> None:
        """Stop the worker within WORKER_EXIT_S (terminated after that)."""
        self.request_stop()
        try:
            self._process.wait(WORKER_EXIT_S)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(WORKER_EXIT_S)
        self._conn.close()
