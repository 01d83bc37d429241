"""`houston bench bus`: camera streams between two processes over zenoh, and CDR speed.

A publisher subprocess sends a stereo pair (1280x720) and an overhead image (1920x1080) as
sensor_msgs/Image at 30 Hz each, stamped with the wall clock just before encoding; this process
receives and decodes them. Reported: latency (stamp to decoded), frames dropped, CPU per process.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, encode
from houston.server.bus.zenoh_session import client_bus, node_bus, open_session

__all__ = ["STREAMS", "BusBenchResult", "bench_bus", "codec_times", "publish"]

STREAMS: dict[str, tuple[int, int]] = {
    "stereo/left/image_raw": (1280, 720),
    "stereo/right/image_raw": (1280, 720),
    "overhead/image_raw": (1920, 1080),
}


def _cpu_s() -> float:
    t = os.times()
    return t.user + t.system


def publish(endpoint: str, duration_s: float, rate_hz: float) -> dict[str, object]:
    """Publisher side: send every stream at `rate_hz` for `duration_s`; returns counts and CPU."""
    bus = node_bus(endpoint)
    session = open_session(bus)
    pubs = {key: session.declare_publisher(key) for key in STREAMS}
    rng = np.random.default_rng(0)
    frames = {key: rng.integers(0, 255, (h, w, 3), dtype=np.uint8) for key, (w, h) in STREAMS.items()}
    ready = session.declare_subscriber("bench/start")
    while ready.try_recv() is None:  # wait until the receiver is listening
        time.sleep(0.01)
    cpu0, start = _cpu_s(), time.monotonic()
    sent = dict.fromkeys(STREAMS, 0)
    n = 0
    while time.monotonic() - start < duration_s:
        for key, pub in pubs.items():
            msg = rc.image_msg(frames[key], time.time(), f"{key}#{sent[key]}")
            pub.put(encode(msg))
            sent[key] += 1
        n += 1
        time.sleep(max(0.0, start + n / rate_hz - time.monotonic()))
    wall = time.monotonic() - start
    cpu = _cpu_s() - cpu0
    time.sleep(0.5)
    session.close()
    return {"sent": sent, "cpu_percent": 100 * cpu / wall, "wall_s": wall}


@dataclass(frozen=True)
class BusBenchResult:
    """Latency (ms), drops and CPU (% of one core) per process."""

    latency_ms_median: float
    latency_ms_p95: float
    sent: dict[str, int]
    received: dict[str, int]
    cpu_percent_publisher: float
    cpu_percent_receiver: float
    codec_us: dict[str, tuple[float, float]]

    def lines(self) -> list[str]:
        """Human-readable report."""
        out = [
            f"latency stamp->decoded: median {self.latency_ms_median:.2f} ms, "
            f"p95 {self.latency_ms_p95:.2f} ms",
        ]
        for key in STREAMS:
            w, h = STREAMS[key]
            dropped = self.sent[key] - self.received[key]
            out.append(
                f"{key:24s} {w}x{h}: sent {self.sent[key]}, received {self.received[key]}, dropped {dropped}"
            )
        out.append(
            f"CPU: publisher {self.cpu_percent_publisher:.0f}% of a core, "
            f"receiver {self.cpu_percent_receiver:.0f}%"
        )
        out.append("CDR per message (encode / decode, median):")
        for name, (enc, dec) in self.codec_us.items():
            out.append(f"  {name:36s} {enc:10.1f} us / {dec:10.1f} us")
        return out


def codec_times(repeats: int = 50) -> dict[str, tuple[float, float]]:
    """Median encode and decode time (microseconds) per message type."""
    from houston.core.interfaces import CameraInfo

    K = np.array([[700.0, 0, 639.5], [0, 700.0, 359.5], [0, 0, 1]])
    samples = {
        "geometry_msgs/PoseStamped": rc.pose_stamped_msg(np.eye(4), 1.0, "world"),
        "sensor_msgs/JointState (6)": rc.joint_state_msg(tuple("abcdef"), np.zeros(6), 1.0),
        "crtk_msgs/OperatingState": rc.operating_state_msg("ENABLED", False, 1.0),
        "sensor_msgs/CameraInfo": rc.camera_info_msg(
            CameraInfo(1280, 720, K, np.hstack([K, np.zeros((3, 1))]), "c"), 1.0
        ),
        "sensor_msgs/Image 1280x720 rgb8": rc.image_msg(np.zeros((720, 1280, 3), np.uint8), 1.0, "c"),
        "sensor_msgs/Image 1920x1080 rgb8": rc.image_msg(np.zeros((1080, 1920, 3), np.uint8), 1.0, "c"),
    }
    out = {}
    for name, msg in samples.items():
        enc, dec = [], []
        payload = encode(msg)
        for _ in range(repeats):
            t0 = time.perf_counter()
            payload = encode(msg)
            t1 = time.perf_counter()
            decode(payload, msg.__msgtype__)
            t2 = time.perf_counter()
            enc.append((t1 - t0) * 1e6)
            dec.append((t2 - t1) * 1e6)
        out[name] = (statistics.median(enc), statistics.median(dec))
    return out


def bench_bus(endpoint: str, duration_s: float = 10.0, rate_hz: float = 30.0) -> BusBenchResult:
    """Run the two-process benchmark and the codec timings."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "houston.server.bench.bus", endpoint, str(duration_s), str(rate_hz)],
        stdout=subprocess.PIPE,
        text=True,
    )
    bus = client_bus(endpoint)
    session = open_session(bus)
    lock = threading.Lock()
    latencies: list[float] = []
    received = dict.fromkeys(STREAMS, 0)

    def on_frame(key: str):
        def callback(sample) -> None:
            msg = decode(sample.payload.to_bytes(), "sensor_msgs/msg/Image")
            rc.rgb_from_image(msg)
            now = time.time()
            with lock:
                latencies.append((now - rc.stamp_s(msg.header)) * 1e3)
                received[key] += 1

        return callback

    subs = [session.declare_subscriber(key, on_frame(key)) for key in STREAMS]
    start_pub = session.declare_publisher("bench/start")
    cpu0, wall0 = _cpu_s(), time.monotonic()
    while proc.poll() is None and not latencies:
        start_pub.put(b"go")
        time.sleep(0.05)
    out, _ = proc.communicate(timeout=duration_s + 60)
    wall = time.monotonic() - wall0
    cpu = _cpu_s() - cpu0
    for sub in subs:
        sub.undeclare()
    session.close()
    report = json.loads(out.strip().splitlines()[-1])
    lat = np.array(latencies) if latencies else np.array([np.nan])
    return BusBenchResult(
        float(np.median(lat)),
        float(np.percentile(lat, 95)),
        {k: int(v) for k, v in report["sent"].items()},
        received,
        float(report["cpu_percent"]),
        100 * cpu / wall,
        codec_times(),
    )


if __name__ == "__main__":
    print(json.dumps(publish(sys.argv[1], float(sys.argv[2]), float(sys.argv[3]))))
