"""Reading a trial recording back for review: every message in time order, and the scene as it
was at any moment (the latest message of each topic at or before that time)."""

from __future__ import annotations

import bisect
import json
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode
from houston.server.bus.keys import CAMERA_TOPICS
from houston.server.recordings.writer import (
    CLOUD,
    EVENTS,
    NEEDLE_STATE,
    VERDICT,
    image_topic,
    jaw_topic,
    joints_topic,
    pose_topic,
)

__all__ = ["Moment", "Recording", "failed_trials", "mcap_file", "read_verdict", "recordings_in"]


@dataclass(frozen=True)
class Moment:
    """The recorded scene at one time: images (RGB) per camera, arm poses (4, 4) and jaws, the
    last needle estimate (JSON) and cloud (points (N, 3), inlier mask (N,)), the phase event."""

    t_s: float
    images: dict[str, np.ndarray] = field(default_factory=dict)
    poses: dict[str, np.ndarray] = field(default_factory=dict)
    joints: dict[str, np.ndarray] = field(default_factory=dict)
    jaws: dict[str, float] = field(default_factory=dict)
    needle: dict[str, Any] | None = None
    cloud: tuple[np.ndarray, np.ndarray] | None = None
    event: dict[str, Any] | None = None


_UNREADABLE = (McapError, OSError, struct.error)  # what a damaged or cut-off file raises


def _unreadable(file: Path, exc: Exception) -> ConfigError:
    return ConfigError(f"{file}: not a readable MCAP file ({str(exc) or type(exc).__name__})")


def mcap_file(path: Path) -> Path:
    """The MCAP file of a recording: `path` itself (one file) or, in the older layout (a ROS 2
    bag directory of metadata.yaml and one .mcap), the .mcap inside it."""
    path = Path(path)
    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files or not files[0].is_file():
        raise ConfigError(f"{path}: no MCAP recording there")
    return files[0]


def recordings_in(folder: Path) -> list[Path]:
    """The trial recordings directly in `folder` (`.mcap` files, or bag directories of the older
    layout), by name; hidden entries (writes in progress) are left out."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.glob("*.mcap") if not p.name.startswith("."))


def read_verdict(path: Path) -> dict[str, Any]:
    """The scorer's verdict of a recording, read alone (the file's index finds it)."""
    file = mcap_file(path)
    try:
        with open(file, "rb") as f:
            for _, _, message in make_reader(f).iter_messages(topics=[VERDICT]):
                verdict: dict[str, Any] = json.loads(decode(message.data, "std_msgs/msg/String").data)
                return verdict
    except _UNREADABLE as exc:
        raise _unreadable(file, exc) from exc
    raise ConfigError(f"{file}: not a HOUSTON trial recording (no verdict)")


class Recording:
    """A trial recording: one .mcap file, or a ROS 2 bag directory holding one (older runs)."""

    def __init__(self, path: Path) -> None:
        self.path = mcap_file(path)
        self._by_topic: dict[str, tuple[list[float], list[tuple[str, bytes]]]] = {}
        try:
            with open(self.path, "rb") as f:
                for schema, channel, message in make_reader(f).iter_messages(log_time_order=True):
                    if schema is None:
                        raise ConfigError(f"{self.path}: {channel.topic} has no message schema")
                    times, payloads = self._by_topic.setdefault(channel.topic, ([], []))
                    times.append(message.log_time / 1e9)
                    payloads.append((schema.name, message.data))
        except _UNREADABLE as exc:
            raise _unreadable(self.path, exc) from exc
        if VERDICT not in self._by_topic:
            raise ConfigError(f"{self.path}: not a HOUSTON trial recording (no verdict)")

    @property
    def topics(self) -> list[str]:
        return sorted(self._by_topic)

    @property
    def span_s(self) -> tuple[float, float]:
        """First and last message time (s)."""
        times = [t for ts, _ in self._by_topic.values() for t in ts]
        return min(times), max(times)

    def verdict(self) -> dict[str, Any]:
        """The scorer's verdict written at the end of the trial."""
        _, payloads = self._by_topic[VERDICT]
        return json.loads(decode(payloads[-1][1], "std_msgs/msg/String").data)

    def events(self) -> list[tuple[float, dict[str, Any]]]:
        """Every phase event with its time."""
        times, payloads = self._by_topic.get(EVENTS, ([], []))
        return [
            (t, json.loads(decode(p, "std_msgs/msg/String").data))
            for t, (_, p) in zip(times, payloads, strict=True)
        ]

    def _latest(self, topic: str, t_s: float) -> tuple[str, bytes] | None:
        if topic not in self._by_topic:
            return None
        times, payloads = self._by_topic[topic]
        i = bisect.bisect_right(times, t_s + 1e-9) - 1
        return payloads[i] if i >= 0 else None

    def at(self, t_s: float) -> Moment:
        """The scene as it was at time `t_s`."""
        images, poses, joints, jaws = {}, {}, {}, {}
        for camera in CAMERA_TOPICS:
            if (latest := self._latest(image_topic(camera), t_s)) is not None:
                images[camera] = rc.rgb_from_compressed(decode(latest[1], latest[0]))
        for arm in ARM_NAMES:
            if (latest := self._latest(pose_topic(arm), t_s)) is not None:
                poses[arm] = rc.T_from_pose(decode(latest[1], latest[0]).pose)
            if (latest := self._latest(jaw_topic(arm), t_s)) is not None:
                jaws[arm] = float(decode(latest[1], latest[0]).position[0])
            if (latest := self._latest(joints_topic(arm), t_s)) is not None:
                joints[arm] = np.asarray(decode(latest[1], latest[0]).position, float)
        needle = self._latest(NEEDLE_STATE, t_s)
        cloud = self._latest(CLOUD, t_s)
        event = self._latest(EVENTS, t_s)
        return Moment(
            t_s,
            images,
            poses,
            joints,
            jaws,
            json.loads(decode(needle[1], needle[0]).data) if needle else None,
            rc.cloud_from_msg(decode(cloud[1], cloud[0])) if cloud else None,
            json.loads(decode(event[1], event[0]).data) if event else None,
        )


def failed_trials(run_dir: Path) -> list[dict[str, Any]]:
    """The trials of an evaluation run that have a recording, failures first; each record's
    `recording` is the recording's path relative to `run_dir` (a .mcap file)."""
    from houston.server.recordings.results import ResultStore

    records = [r for r in ResultStore(Path(run_dir)).records() if r.get("recording")]
    return sorted(records, key=lambda r: (bool(r["success"]), r["key"]))
