"""Trial recordings: one rosbag2 MCAP file per trial with standard ROS 2 message types, for
Foxglove, `ros2 bag play` and the console's review mode.

What the controller saw and did: every camera window it read (JPEG CompressedImage + the
window's CameraInfo), the encoder poses and jaw of both arms at each read and event, every
needle estimate (PointCloud2 with an `inlier` field, the fitted circle's frame and its
NeedleState as JSON), the phase events; and what the scorer knows: the true needle and tool
poses, and the verdict at the end.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from houston.control.handover_events import HandoverEvent
from houston.control.needle_observer import Observer, needle_frame
from houston.control.read_listeners import ListenedCamera, ListenedObserver
from houston.core.interfaces import Arm, Camera, CameraImage
from houston.core.needle_state import NeedleState
from houston.core.safety import JOINT_NAMES
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import typestore
from houston.server.bus.keys import JAW_MEASURED_JS, MEASURED_CP, MEASURED_JS, image_key, info_key

__all__ = [
    "CLOUD",
    "EVENTS",
    "NEEDLE_STATE",
    "VERDICT",
    "TrialRecorder",
    "image_topic",
    "info_topic",
    "jaw_topic",
    "joints_topic",
    "pose_topic",
    "topic_types",
    "true_tool_topic",
]

EVENTS, VERDICT, NEEDLE_STATE = "/houston/events", "/houston/verdict", "/houston/needle_state"
CLOUD, NEEDLE_POSE, TRUE_NEEDLE = "/houston/needle/cloud", "/houston/needle/pose", "/truth/needle"


def image_topic(camera: str) -> str:
    """The recorded (JPEG) image of a camera: its bus image key, ROS's compressed transport."""
    return f"/{image_key(camera)}/compressed"


def info_topic(camera: str) -> str:
    """The recorded calibration of the window a camera's image shows."""
    return f"/{info_key(camera)}"


def pose_topic(arm: str) -> str:
    return f"/{MEASURED_CP.for_arm(arm)}"


def joints_topic(arm: str) -> str:
    return f"/{MEASURED_JS.for_arm(arm)}"


def jaw_topic(arm: str) -> str:
    return f"/{JAW_MEASURED_JS.for_arm(arm)}"


def true_tool_topic(arm: str) -> str:
    return f"/truth/{arm}/tool"


def topic_types(cameras: list[str], arms: list[str]) -> dict[str, str]:
    """Every topic of a recording and its ROS 2 message type."""
    string, pose = "std_msgs/msg/String", "geometry_msgs/msg/PoseStamped"
    types = {EVENTS: string, VERDICT: string, NEEDLE_STATE: string, CLOUD: "sensor_msgs/msg/PointCloud2"}
    types |= {NEEDLE_POSE: pose, TRUE_NEEDLE: pose}
    for c in cameras:
        types |= {
            image_topic(c): "sensor_msgs/msg/CompressedImage",
            info_topic(c): "sensor_msgs/msg/CameraInfo",
        }
    for a in arms:
        joints = "sensor_msgs/msg/JointState"
        types |= {
            pose_topic(a): pose,
            joints_topic(a): joints,
            jaw_topic(a): joints,
            true_tool_topic(a): pose,
        }
    return types


class TrialRecorder:
    """Collects a trial in memory (images stay raw until written) and writes it as one MCAP file."""

    def __init__(self) -> None:
        self._samples: list[tuple[str, float, Any]] = []
        self._world: Any = None
        self._arms: dict[str, Arm] = {}
        self._cameras: list[str] = []

    def attach(self, world: Any, arms: dict[str, Arm]) -> None:
        """The simulator (its clock and ground truth) and the arms the controller commands."""
        self._world, self._arms = world, arms

    @property
    def now_s(self) -> float:
        return float(self._world.time_s) if self._world is not None else 0.0

    def _add(self, topic: str, message: Any) -> None:
        self._samples.append((topic, self.now_s, message))

    def _arm_states(self) -> None:
        t = self.now_s
        for name, arm in self._arms.items():
            self._add(pose_topic(name), rc.pose_stamped_msg(arm.measured_cp(), t, "world"))
            self._add(joints_topic(name), rc.joint_state_msg(JOINT_NAMES, arm.measured_jp(), t))
            self._add(jaw_topic(name), rc.joint_state_msg(("jaw",), np.array([arm.jaw_measured()]), t))
            if self._world is not None:
                T = self._world.T_world_tool_true(name)
                self._add(true_tool_topic(name), rc.pose_stamped_msg(T, t, "world"))
        if self._world is not None:
            self._add(TRUE_NEEDLE, rc.pose_stamped_msg(self._world.T_world_needle(), t, "world"))

    def image(self, name: str, camera: Camera, image: CameraImage) -> None:
        """A window the controller read (raw until written)."""
        if name not in self._cameras:
            self._cameras.append(name)
        self._add(info_topic(name), rc.camera_info_msg(camera.info.window(image.roi), self.now_s))
        self._samples.append((image_topic(name), self.now_s, ("jpeg", image.rgb, image.frame_id)))
        self._arm_states()

    def needle(self, state: NeedleState) -> None:
        """An estimate of the needle (world frame)."""
        t = self.now_s
        self._add(NEEDLE_STATE, rc.string_msg(json.dumps(state.to_json())))
        cloud = np.asarray(state.cloud, float).reshape(-1, 3)
        mask = (
            np.asarray(state.inlier_mask, bool)
            if len(state.inlier_mask) == len(cloud)
            else np.zeros(len(cloud))
        )
        self._add(CLOUD, rc.point_cloud_msg(cloud, mask.astype(np.uint8), t, state.frame_id or "world"))
        if state.found and state.tip is not None:
            self._add(NEEDLE_POSE, rc.pose_stamped_msg(needle_frame(state), t, state.frame_id or "world"))

    def event(self, e: HandoverEvent) -> None:
        """A phase event of the handover loop."""
        fields = {
            "phase": e.phase,
            "arm": e.arm,
            "iteration": e.iteration,
            "update_size": None if not np.isfinite(e.update_size) else e.update_size,
            "inliers": e.inliers,
            "text": e.text,
        }
        self._add(EVENTS, rc.string_msg(json.dumps(fields)))
        self._arm_states()

    def wrap_cameras(self, cameras: Mapping[str, Camera]) -> dict[str, Camera]:
        """The cameras, each recording what it reads."""
        return {name: ListenedCamera(name, camera, self.image) for name, camera in cameras.items()}

    def wrap_observer(self, observer: Observer) -> Observer:
        """The observer, recording every estimate."""
        return ListenedObserver(observer, self.needle)

    def write(self, path: Path, verdict: dict[str, Any]) -> Path:
        """Write the recording as the one file `path` (a rosbag2 MCAP file: ROS 2 CDR messages
        with their ros2msg schemas, which Foxglove and `ros2 bag play` open), atomically: it
        is written under a hidden staging folder beside `path` and moved into place whole."""
        self._add(VERDICT, rc.string_msg(json.dumps(verdict)))
        path = Path(path)
        staging = path.parent / f".{path.name}.partial"
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        try:
            bag = staging / "bag"
            store = typestore()
            types = topic_types(self._cameras, list(self._arms))
            with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
                connections = {
                    topic: writer.add_connection(topic, kind, typestore=store)
                    for topic, kind in types.items()
                }
                for topic, t, message in sorted(self._samples, key=lambda s: s[1]):
                    if isinstance(message, tuple):
                        message = rc.compressed_image_msg(message[1], t, message[2])
                    writer.write(
                        connections[topic], round(t * 1e9), store.serialize_cdr(message, message.__msgtype__)
                    )
            if path.is_dir():
                shutil.rmtree(path)
            os.replace(bag / f"{bag.name}.mcap", path)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        return path
