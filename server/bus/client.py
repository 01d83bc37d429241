"""The bus client: the arm, camera and simulator-service interfaces over zenoh.

The controller, the console and the runners work unchanged on these or on the in-process
simulator. The client notices within about a second that the node went away (its liveliness
token disappears, or its data stops): arms then report DISABLED; zenoh reconnects by itself
when the node returns.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
import zenoh

from houston.core.bench import BenchConfig
from houston.core.calibration_target import CharucoTarget
from houston.core.errors import BusUnavailable, ConfigError, HoustonError
from houston.core.interfaces import CameraImage, CameraInfo, CommandResult, DepthImage, OperatingState, Roi
from houston.core.psm import PsmKinematics
from houston.core.rig import GroundTruth
from houston.core.safety import JOINT_NAMES, CommandLimits, SafeArm
from houston.core.transforms import rotation_angle
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import BusDecodeError, decode, encode, msg_class
from houston.server.bus.keys import (
    CAMERA_INFO,
    CAMERA_TOPICS,
    CLOCK,
    IMAGE,
    JAW_MEASURED_JS,
    JAW_MOVE_JP,
    MEASURED_CP,
    MEASURED_JS,
    MOVE_CP,
    MOVE_JP,
    OPERATING_STATE,
    OPERATING_STATE_KEY,
    SERVO_CP,
    SERVO_JP,
    SETPOINT_CP,
    SETPOINT_JS,
    SIM_ALIVE_TOKEN,
    SIM_RENDER,
    STATE_COMMAND,
    STEREO_DEPTH,
    BusKey,
    image_key,
    info_key,
)
from houston.server.bus.zenoh_session import BusConfig

__all__ = [
    "JAW_DONE_TOLERANCE_RAD",
    "SETTLED_SAMPLES",
    "STALE_AFTER_S",
    "STAMP_RESOLUTION_S",
    "BusArm",
    "BusCamera",
    "BusConnection",
    "BusDepthCamera",
    "BusSimControl",
    "bus_arm",
    "header_stamp_s",
]

_Sample = tuple[bytes, float, int]  # payload, monotonic receive time, sequence number

# How close (rad) a measured jaw must come to its goal, or how far it must have moved, for a
# jaw motion to count as done: above the jaw encoder's offset and noise (the simulated one:
# `houston.sim.jaw_encoder`, about 1.5 deg and 0.5 deg).
JAW_DONE_TOLERANCE_RAD = 0.05

# After this many operating-state samples since a command was sent, an idle arm has done what
# it will do with it: the node takes commands at the start of its next tick and reports busy
# while it moves, so a command it refused, or a motion it clipped short of the goal, ends the
# wait here instead of at its timeout.
SETTLED_SAMPLES = 5

# A key with no sample for this long (s) is stale: an arm whose state is stale reads DISABLED, so
# a node that dies or hangs stops the controller within about this long.
STALE_AFTER_S = 1.0


# A header stamp is whole nanoseconds: a simulated time compared with one is compared to within this.
STAMP_RESOLUTION_S = 1e-9


def header_stamp_s(payload: bytes) -> float:
    """Stamp (s) of a CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = struct.unpack_from("<iI", payload, 4)
    return sec + nanosec * 1e-9


class BusConnection:
    """Latest sample of each subscribed key, the node's liveliness, and publishing/queries."""

    def __init__(
        self,
        session: zenoh.Session,
        bus: BusConfig,
        expect_sim_token: bool = True,
        stale_after_s: float = STALE_AFTER_S,
    ) -> None:
        self.session = session
        self.bus = bus
        self.expect_sim_token = expect_sim_token
        self.stale_after_s = stale_after_s
        self._cond = threading.Condition()
        self._latest: dict[str, _Sample] = {}
        self._seq: dict[str, int] = {}
        self._subs: dict[str, zenoh.Subscriber] = {}
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._alive = False
        self._token_sub = session.liveliness().declare_subscriber(
            bus.key(SIM_ALIVE_TOKEN), self._on_token, history=True
        )

    def _on_token(self, sample: zenoh.Sample) -> None:
        with self._cond:
            self._alive = sample.kind == zenoh.SampleKind.PUT
            self._cond.notify_all()

    @property
    def node_alive(self) -> bool:
        """Whether the simulator node's liveliness token is present (always True for a robot)."""
        return self._alive or not self.expect_sim_token

    def subscribe(self, name: str) -> None:
        """Start caching key `name` (idempotent)."""
        if name in self._subs:
            return

        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload.to_bytes()
            with self._cond:
                seq = self._seq.get(name, 0) + 1
                self._seq[name] = seq
                self._latest[name] = (payload, time.monotonic(), seq)
                self._cond.notify_all()

        self._subs[name] = self.session.declare_subscriber(self.bus.key(name), on_sample)

    def unsubscribe(self, name: str) -> None:
        """Stop receiving key `name`."""
        sub = self._subs.pop(name, None)
        if sub is not None:
            sub.undeclare()

    def latest(self, name: str) -> _Sample | None:
        """The newest sample of `name`, if any."""
        with self._cond:
            return self._latest.get(name)

    def seq(self, name: str) -> int:
        """How many samples of `name` have arrived."""
        with self._cond:
            return self._seq.get(name, 0)

    def fresh(self, name: str) -> bool:
        """Whether `name` had a sample within `stale_after_s` and the node is alive."""
        sample = self.latest(name)
        return self.node_alive and sample is not None and time.monotonic() - sample[1] < self.stale_after_s

    def wait_sample(self, name: str, after_seq: int, timeout_s: float) -> _Sample | None:
        """The first sample of `name` with sequence number > after_seq, or None on timeout."""
        end = time.monotonic() + timeout_s
        with self._cond:
            while True:
                sample = self._latest.get(name)
                if sample is not None and sample[2] > after_seq:
                    return sample
                remaining = end - time.monotonic()
                if remaining <= 0:
                    return None
                self._cond.wait(remaining)

    def wait_stamp(self, name: str, at_least_s: float, timeout_s: float) -> bool:
        """Block until the newest sample of `name` (a message whose first field is a Header) is
        stamped `at_least_s` (s) or later; False on timeout."""
        end = time.monotonic() + timeout_s
        with self._cond:
            while True:
                sample = self._latest.get(name)
                if sample is not None and header_stamp_s(sample[0]) >= at_least_s - STAMP_RESOLUTION_S:
                    return True
                remaining = end - time.monotonic()
                if remaining <= 0:
                    return False
                self._cond.wait(remaining)

    def publish(self, name: str, message: Any) -> None:
        """Put a message on key `name`."""
        if name not in self._pubs:
            self._pubs[name] = self.session.declare_publisher(self.bus.key(name))
        self._pubs[name].put(encode(message))

    def query(self, name: str, request: Any | None, reply_type: str, timeout_s: float = 5.0) -> Any:
        """Ask service `name`; the decoded reply, or BusUnavailable."""
        payload = encode(request) if request is not None else None
        for reply in self.session.get(self.bus.key(name), payload=payload, timeout=timeout_s):
            if reply.ok is not None:
                return decode(reply.ok.payload.to_bytes(), reply_type)
            error = reply.err.payload.to_bytes().decode(errors="replace") if reply.err is not None else ""
            raise BusUnavailable(f"{name} failed: {error}")
        raise BusUnavailable(f"no answer from {name} within {timeout_s:.1f} s (is `houston sim` running?)")


class BusArm:
    """One PSM over the bus (simulator node or a real dVRK through zenoh-bridge-ros2dds).

    It sends what it is given; `bus_arm` wraps it in the safety layer (`SafeArm`)."""

    def __init__(
        self,
        connection: BusConnection,
        name: str,
        bench: BenchConfig,
        goal_tolerance: float = 1e-6,
    ) -> None:
        self.name = name
        self._conn = connection
        self._bench = bench
        self._T_world_base = bench.arm(name).T_world_base
        self._goal_tolerance = goal_tolerance
        self._done: Callable[[], bool] = lambda: True
        self._sent_seq = 0
        for key in self.state_keys():
            connection.subscribe(key)

    def _key(self, key: BusKey) -> str:
        return key.for_arm(self.name)

    def state_keys(self) -> tuple[str, ...]:
        """Keys this arm caches."""
        cached = (MEASURED_JS, SETPOINT_JS, MEASURED_CP, SETPOINT_CP, JAW_MEASURED_JS, OPERATING_STATE_KEY)
        return tuple(self._key(k) for k in cached)

    def _msg(self, key: BusKey) -> Any:
        name = self._key(key)
        sample = self._conn.latest(name)
        if sample is None:
            raise BusUnavailable(f"no {name} received yet")
        try:
            return decode(sample[0], key.msg_type)
        except BusDecodeError as exc:
            # A garbled sample (seen after a peer resumed from a hang) is a transient fault.
            raise BusUnavailable(f"malformed {name}: {exc}") from None

    @property
    def T_world_base(self) -> np.ndarray:
        return self._T_world_base.copy()

    def operating_state(self) -> OperatingState:
        if not self._conn.fresh(self._key(MEASURED_JS)):
            return OperatingState.DISABLED
        sample = self._conn.latest(self._key(OPERATING_STATE_KEY))
        if sample is None:
            return OperatingState.ENABLED
        try:
            state = decode(sample[0], OPERATING_STATE).state
        except BusDecodeError:
            return OperatingState.FAULT
        return OperatingState(state) if state in OperatingState.__members__ else OperatingState.FAULT

    def wait_connected(self, timeout_s: float = 5.0) -> bool:
        """Block until every state key of the arm is fresh (ENABLED or DISABLED by command)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if all(self._conn.fresh(key) for key in self.state_keys()):
                return True
            time.sleep(0.02)
        return False

    def measured_jp(self) -> np.ndarray:
        return rc.positions_from_joint_state(self._msg(MEASURED_JS), 6)

    def setpoint_jp(self) -> np.ndarray:
        return rc.positions_from_joint_state(self._msg(SETPOINT_JS), 6)

    def measured_cp(self) -> np.ndarray:
        return rc.T_from_pose(self._msg(MEASURED_CP).pose)

    def jaw_measured(self) -> float:
        return float(rc.positions_from_joint_state(self._msg(JAW_MEASURED_JS), 1)[0])

    def _send(
        self, key: BusKey, message: Any, sent: np.ndarray | None, done: Callable[[], bool]
    ) -> CommandResult:
        if self.operating_state() is not OperatingState.ENABLED:
            return CommandResult(False, f"{self.name} is {self.operating_state().value}")
        self._done = done
        self._sent_seq = self._conn.seq(self._key(OPERATING_STATE_KEY))
        self._conn.publish(self._key(key), message)
        return CommandResult(True, sent=sent)

    def _idle(self) -> bool:
        return not self._msg(OPERATING_STATE_KEY).is_busy

    def _settled(self) -> bool:
        """Idle, SETTLED_SAMPLES or more state samples after the last command."""
        key = self._key(OPERATING_STATE_KEY)
        return self._conn.seq(key) - self._sent_seq >= SETTLED_SAMPLES and self._idle()

    def _joint(self, key: BusKey, q: np.ndarray) -> CommandResult:
        q_ok = np.asarray(q, dtype=float)

        def done() -> bool:
            at_goal = bool(np.all(np.abs(self.setpoint_jp() - q_ok) < self._goal_tolerance))
            return (self._idle() and at_goal) or self._settled()

        return self._send(key, rc.joint_state_msg(JOINT_NAMES, q_ok, 0.0), q_ok, done)

    def _cartesian(self, key: BusKey, T_world_tool: np.ndarray) -> CommandResult:
        T = np.asarray(T_world_tool, dtype=float)

        def done() -> bool:
            T_set = rc.T_from_pose(self._msg(SETPOINT_CP).pose)
            close = (
                np.linalg.norm(T_set[:3, 3] - T[:3, 3]) < 1e-4
                and rotation_angle(T_set[:3, :3], T[:3, :3]) < 1e-3
            )
            return (self._idle() and bool(close)) or self._settled()

        return self._send(key, rc.pose_stamped_msg(T, 0.0, "world"), T, done)

    def servo_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint(SERVO_JP, q)

    def move_jp(self, q: np.ndarray) -> CommandResult:
        return self._joint(MOVE_JP, q)

    def servo_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian(SERVO_CP, T_world_tool)

    def move_cp(self, T_world_tool: np.ndarray) -> CommandResult:
        return self._cartesian(MOVE_CP, T_world_tool)

    def jaw_move(self, angle_rad: float) -> CommandResult:
        angle = float(angle_rad)
        before = self.jaw_measured()

        def done() -> bool:
            # The jaw ends at its goal, or stops early on the wire it grasped; the encoder's
            # offset and noise (a few tenths of a degree) stay under the tolerance.
            jaw = self.jaw_measured()
            tolerance = JAW_DONE_TOLERANCE_RAD
            stopped = abs(jaw - angle) < tolerance or abs(jaw - before) > tolerance
            return (self._idle() and stopped) or self._settled()

        message = rc.joint_state_msg(("jaw",), np.array([angle]), 0.0)
        return self._send(JAW_MOVE_JP, message, np.array([angle]), done)

    def state_command(self, command: str) -> None:
        """Send a CRTK state command (`enable`, `disable`, `home`)."""
        StringStamped = msg_class("crtk_msgs/msg/StringStamped")
        self._conn.publish(self._key(STATE_COMMAND), StringStamped(header=rc.header(0.0), string=command))

    def hold(self) -> CommandResult:
        """CRTK `hold`: the robot stops where it is."""
        self.state_command("hold")
        return CommandResult(True)

    def wait(self, timeout_s: float = 10.0) -> bool:
        """Block until the state shows the last command done: the setpoint at its goal and the
        arm not busy (wall seconds; False on timeout or if the arm went away)."""
        key = self._key(OPERATING_STATE_KEY)
        end = time.monotonic() + timeout_s
        seq = self._conn.seq(key)
        while True:
            if self.operating_state() is not OperatingState.ENABLED:
                return False
            try:
                if self._done():
                    return self._settle_caches(end)
            except BusUnavailable:
                pass
            sample = self._conn.wait_sample(key, seq, max(0.0, end - time.monotonic()))
            if sample is None:
                return False
            seq = sample[2]

    def _settle_caches(self, end: float) -> bool:
        # Subscribers' callbacks run on several threads, so another key's cached sample may still
        # predate the tick that reported the motion done: wait for one newer sample of each.
        keys = self.state_keys()
        seqs = [self._conn.seq(k) for k in keys]
        for key, seq in zip(keys, seqs, strict=True):
            if self._conn.wait_sample(key, seq, max(0.0, end - time.monotonic())) is None:
                return False
        return True


def bus_arm(
    connection: BusConnection,
    name: str,
    bench: BenchConfig,
    kinematics: PsmKinematics | None = None,
    limits: CommandLimits | None = None,
) -> SafeArm:
    """One PSM over the bus behind the safety layer, inside the bench's workspace box."""
    return SafeArm.on_bench(BusArm(connection, name, bench), bench, kinematics, limits)


def _inside(roi: Roi | None, width: int, height: int, what: str) -> Roi:
    """`roi` (the whole width x height image if None); HoustonError if it leaves the image."""
    roi = roi or Roi(0, 0, width, height)
    if roi.u0 < 0 or roi.v0 < 0 or roi.u0 + roi.width > width or roi.v0 + roi.height > height:
        raise HoustonError(f"window {roi} lies outside the {width}x{height} {what}")
    return roi


def _window(image: np.ndarray, roi: Roi | None, what: str) -> tuple[np.ndarray, Roi]:
    """The window `roi` of an (H, W, ...) image (all of it if None), copied; HoustonError if the
    window leaves the image."""
    roi = _inside(roi, image.shape[1], image.shape[0], what)
    return image[roi.slices()].copy(), roi


class BusCamera:
    """One camera over the bus; `read` returns an image taken after the call.

    On a simulator node (`rendered`), a read asks `sim/render` for just its window, rendered
    from the scene as it is when the node gets the request; on a robot it waits for the next
    frame of the camera's stream and crops it (the stream is subscribed at the first read)."""

    def __init__(
        self,
        connection: BusConnection,
        name: str,
        bench: BenchConfig,
        timeout_s: float = 10.0,
        rendered: bool = False,
    ) -> None:
        if name not in CAMERA_TOPICS:
            raise ConfigError(f"unknown camera {name!r}; expected one of {sorted(CAMERA_TOPICS)}")
        self.name = name
        self._conn = connection
        self._image_key, self._info_key = image_key(name), info_key(name)
        self._timeout_s = timeout_s
        self._rendered = rendered
        self._streaming = False
        config = bench.stereo if name.startswith("stereo") else bench.overhead
        T = config.T_world_camera
        if name == "stereo_right":
            T = T.copy()
            T[:3, 3] += T[:3, 0] * config.baseline_m
        self._T_world_camera = T
        connection.subscribe(self._info_key)

    @property
    def info(self) -> CameraInfo:
        key = self._info_key
        sample = self._conn.latest(key) or self._conn.wait_sample(key, 0, self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no {key} received")
        return rc.camera_info_from_msg(decode(sample[0], CAMERA_INFO))

    @property
    def T_world_camera(self) -> np.ndarray:
        return self._T_world_camera.copy()

    def read(self, roi: Roi | None = None) -> CameraImage:
        if self._rendered:
            return self._render(roi)
        key = self._image_key
        if not self._streaming:
            self._conn.subscribe(key)
            self._streaming = True
        sample = self._conn.wait_sample(key, self._conn.seq(key), self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no image on {key} within {self._timeout_s:.1f} s")
        msg = decode(sample[0], IMAGE)
        crop, roi = _window(rc.rgb_from_image(msg), roi, f"image of {self.name}")
        return CameraImage(crop, rc.stamp_s(msg.header), msg.header.frame_id, roi)

    def _render(self, roi: Roi | None) -> CameraImage:
        info = self.info
        window = _inside(roi, info.width, info.height, f"image of {self.name}")
        request = msg_class(SIM_RENDER.msg_type)(
            camera=self.name, u0=window.u0, v0=window.v0, width=window.width, height=window.height
        )
        msg = self._conn.query(SIM_RENDER.name, request, IMAGE, self._timeout_s)
        rgb = rc.rgb_from_image(msg)
        if rgb.shape[:2] != (window.height, window.width):
            raise BusUnavailable(f"{SIM_RENDER.name} answered {rgb.shape[1]}x{rgb.shape[0]} for {window}")
        return CameraImage(rgb, rc.stamp_s(msg.header), msg.header.frame_id, window)

    def close(self) -> None:
        """Stop receiving images (the simulator then stops rendering them)."""
        if self._streaming:
            self._conn.unsubscribe(self._image_key)
            self._streaming = False


class BusDepthCamera:
    """The stereo camera's own depth over the bus (`stereo/depth`, 32FC1 in the left camera's
    frame); subscribed at the first read, since producing it costs the camera side a matcher run
    per frame."""

    name = "stereo_depth"
    KEY = STEREO_DEPTH.name

    def __init__(self, connection: BusConnection, left: BusCamera, timeout_s: float = 10.0) -> None:
        self._conn, self._left, self._timeout_s = connection, left, timeout_s
        self._subscribed = False

    @property
    def info(self) -> CameraInfo:
        return self._left.info

    @property
    def T_world_camera(self) -> np.ndarray:
        return self._left.T_world_camera

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        if not self._subscribed:
            self._conn.subscribe(self.KEY)
            self._subscribed = True
        sample = self._conn.wait_sample(self.KEY, self._conn.seq(self.KEY), self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no depth on {self.KEY} within {self._timeout_s:.1f} s")
        msg = decode(sample[0], IMAGE)
        crop, roi = _window(rc.depth_from_image(msg), roi, "depth image")
        return DepthImage(crop, rc.stamp_s(msg.header), msg.header.frame_id, roi)

    def close(self) -> None:
        """Stop receiving depth."""
        if self._subscribed:
            self._conn.unsubscribe(self.KEY)
            self._subscribed = False


class _StateKeys(Protocol):
    def state_keys(self) -> tuple[str, ...]: ...


class BusSimControl:
    """Simulator services over the bus (`sim/` queryables): for the scorer, never the controller."""

    def __init__(
        self, connection: BusConnection, arms: Sequence[_StateKeys] = (), timeout_s: float = 10.0
    ) -> None:
        self._conn = connection
        self._arms = list(arms)
        self._timeout_s = timeout_s
        self._reset_window_s = 2.0
        self._replied_time_s: float | None = None
        connection.subscribe(CLOCK.name)

    def replied_time_s(self) -> float:
        """The sim time (s) the last reset or step here replied with; the clock key's latest
        before either."""
        return self.sim_time_s() if self._replied_time_s is None else self._replied_time_s

    def reset(self, config_id: int, needle_id: int = 1, seed: int = 0, giver: str = "PSM1") -> None:
        SimReset = msg_class("houston_msgs/msg/SimReset")
        request = SimReset(config_id=config_id, needle_id=needle_id, seed=seed, giver=giver)
        keys = [key for arm in self._arms for key in arm.state_keys()]
        before = {k: header_stamp_s(s[0]) if (s := self._conn.latest(k)) else float("-inf") for k in keys}
        reply = self._conn.query("sim/reset", request, "houston_msgs/msg/SimReply", self._timeout_s)
        if not reply.ok:
            raise ConfigError(reply.reason)
        self._replied_time_s = float(reply.sim_time_s)
        # Samples published before the reset may still be in flight. They are stamped no earlier
        # than the last one seen before it, and the new trial's clock restarts near zero.
        newest = float(reply.sim_time_s) + self._reset_window_s
        # Samples of one key arrive in order, so once one from after the reset is cached, no older
        # one replaces it; until then the arm keeps reporting its last state (never "no state").
        for key in keys:
            seq = self._conn.seq(key)
            end = time.monotonic() + self._timeout_s
            while True:
                sample = self._conn.wait_sample(key, seq, max(0.0, end - time.monotonic()))
                if sample is None:
                    raise BusUnavailable(f"no {key} after reset")
                stamp = header_stamp_s(sample[0])
                if stamp < before[key] or stamp <= newest:
                    break
                seq = sample[2]

    def step(self, duration_s: float, until_idle: str = "") -> tuple[float, bool]:
        """Advance simulated time by `duration_s` (s, whole physics steps) or, with `until_idle`
        an arm's name, until that arm is still (at most that long). Returns the sim time after
        and whether the arm came to rest, once every arm's state at that instant is cached here
        (so what is read next is of the new instant)."""
        reply = self._conn.query(
            "sim/step",
            msg_class("houston_msgs/msg/SimStep")(duration_s=duration_s, until_idle=until_idle),
            "houston_msgs/msg/SimReply",
            self._timeout_s + duration_s,
        )
        if not reply.ok:
            raise HoustonError(reply.reason)
        after = self._replied_time_s = float(reply.sim_time_s)
        for key in (*(key for arm in self._arms for key in arm.state_keys()), CLOCK.name):
            if not self._conn.wait_stamp(key, after, self._timeout_s):
                raise BusUnavailable(f"no {key} at sim time {after:.3f} s after a step")
        return after, bool(reply.idle)

    def hold_plate(self, arm: str, target: CharucoTarget) -> None:
        self._plate(arm, target)

    def release_plate(self) -> None:
        self._plate("", CharucoTarget())

    def _plate(self, arm: str, target: CharucoTarget) -> None:
        request = msg_class("houston_msgs/msg/SimPlate")(
            arm=arm,
            squares_x=target.squares_x,
            squares_y=target.squares_y,
            square_m=target.square_m,
            marker_m=target.marker_m,
            dictionary=target.dictionary,
        )
        reply = self._conn.query("sim/plate", request, "houston_msgs/msg/SimReply", self._timeout_s)
        if not reply.ok:
            raise ConfigError(reply.reason)

    def ground_truth(self) -> GroundTruth:
        msg = self._conn.query("sim/ground_truth", None, "houston_msgs/msg/SimGroundTruth", self._timeout_s)
        return GroundTruth(
            tuple(msg.holders),
            rc.T_from_pose(msg.needle_pose),
            {n: rc.T_from_pose(p) for n, p in zip(msg.tool_names, msg.tool_poses, strict=True)},
            rc.stamp_s(msg.header),
            int(msg.config_id),
            int(msg.needle_id),
        )

    def sim_time_s(self) -> float:
        """Latest simulated time on the clock key (s)."""
        sample = self._conn.latest(CLOCK.name) or self._conn.wait_sample(CLOCK.name, 0, self._timeout_s)
        if sample is None:
            raise BusUnavailable("no sim clock received")
        clock = decode(sample[0], CLOCK.msg_type).clock
        return clock.sec + clock.nanosec * 1e-9

    def settle(self, duration_s: float) -> None:
        end = self.sim_time_s() + duration_s
        deadline = time.monotonic() + self._timeout_s + duration_s * 10
        while self.sim_time_s() < end and time.monotonic() < deadline:
            self._conn.wait_sample(CLOCK.name, self._conn.seq(CLOCK.name), 1.0)

    def diagnostics(self) -> dict[str, tuple[int, int]]:
        """Per command key: (accepted, dropped) counts at the node."""
        msg = self._conn.query("sim/diagnostics", None, "houston_msgs/msg/NodeDiagnostics", self._timeout_s)
        return {k: (int(a), int(d)) for k, a, d in zip(msg.keys, msg.accepted, msg.dropped, strict=True)}
