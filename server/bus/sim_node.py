"""`houston sim`: the simulator as a bus node speaking the dVRK's CRTK topics in ROS 2 CDR.

The node's own thread keeps time like a robot: each tick it drains the command subscribers and
service queryables, advances simulated time to keep pace with the wall clock (times
`realtime_factor`) and publishes arm state and the sim clock; nothing on it takes long, so the
state flows at `state_rate_hz` whatever the cameras cost. Cameras render in worker processes
(`render_worker.py`): windows on request (`sim/render`, the controller's reads) in one, full
images for subscribers in the other, at most one frame in flight so slow renders drop frames
rather than queue stale ones. Bad commands are dropped, counted and logged; nothing stops the
node.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections import Counter
from typing import Any

import numpy as np
import zenoh

from houston.core.calibration_target import CharucoTarget, nominal_T_tool_target
from houston.core.errors import HoustonError
from houston.core.interfaces import CommandResult, Roi
from houston.core.safety import JOINT_NAMES
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, encode, msg_class
from houston.server.bus.keys import (
    ARM_KEYS,
    CAMERA_KEYS,
    CAMERA_TOPICS,
    CLOCK,
    JAW_MEASURED_JS,
    JOINT_STATE,
    LOCAL_MEASURED_CP,
    MEASURED_CP,
    MEASURED_JS,
    OPERATING_STATE_KEY,
    POSE_STAMPED,
    SETPOINT_CP,
    SETPOINT_JS,
    SIM_ALIVE_TOKEN,
    SIM_KEYS,
    STEREO_DEPTH,
    STRING_STAMPED,
    Direction,
    arm_suffix,
    image_key,
    info_key,
)
from houston.server.bus.node_config import NodeConfig
from houston.server.bus.render_worker import Done, RenderWorker, StreamDone, StreamJob, WindowDone, WindowJob
from houston.server.bus.zenoh_session import BusConfig
from houston.sim.arm import sim_arms
from houston.sim.world import SimWorld

__all__ = ["MAX_STEP_S", "PARENT_WATCH_S", "SimNode", "render_roi", "serve_forever"]

log = logging.getLogger(__name__)

MAX_STEP_S = 60.0
"""The longest simulated time one sim/step may ask for (s)."""


def _reply(query: zenoh.Query, message: Any) -> None:
    query.reply(query.key_expr, encode(message))
    query.drop()


def render_roi(request: Any, width: int, height: int) -> Roi | None:
    """The window a `houston_msgs/msg/RenderRequest` asks for in a width x height image (None:
    all of it); HoustonError if it leaves the image or is empty."""
    if request.width == 0 and request.height == 0:
        return None
    u0, v0, w, h = (int(request.u0), int(request.v0), int(request.width), int(request.height))
    if w < 1 or h < 1 or u0 + w > width or v0 + h > height:
        raise HoustonError(f"window at ({u0}, {v0}) of {w}x{h} lies outside the {width}x{height} image")
    return Roi(u0, v0, w, h)


def _matching(publisher: zenoh.Publisher) -> bool:
    """Whether any subscriber matches the publisher (it renders only what someone reads)."""
    status = publisher.matching_status
    return bool(status.matching)  # type: ignore[attr-defined]  # zenoh's stub says bool; it is MatchingStatus


class SimNode:
    """The simulator on the bus."""

    def __init__(self, world: SimWorld, session: zenoh.Session, bus: BusConfig, config: NodeConfig) -> None:
        self.world = world
        self.session = session
        self.bus = bus
        self.config = config
        self.arms = sim_arms(world)
        self.enabled = dict.fromkeys(self.arms, True)
        self._busy_pending = dict.fromkeys(self.arms, False)
        self.accepted: Counter[str] = Counter()
        self.dropped: Counter[str] = Counter()
        self.last_reason = ""
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._subs: list[tuple[str, str, str, zenoh.Subscriber]] = []
        for arm in self.arms:
            for key in ARM_KEYS:
                name = key.for_arm(arm)
                if key.direction is Direction.FROM_ROBOT:
                    self._pubs[name] = session.declare_publisher(bus.key(name))
                else:
                    command = arm_suffix(key)
                    self._subs.append((name, arm, command, session.declare_subscriber(bus.key(name))))
        for key in CAMERA_KEYS:
            self._pubs[key.name] = session.declare_publisher(bus.key(key.name))
        self._pubs[CLOCK.name] = session.declare_publisher(bus.key(CLOCK.name))
        self._queryables = {k.name: session.declare_queryable(bus.key(k.name)) for k in SIM_KEYS}
        self._pending: dict[int, zenoh.Query] = {}
        self._pending_lock = threading.Lock()
        self._request_ids = itertools.count()
        self._windows = RenderWorker(world.bench, world.options, self._on_rendered, "windows")
        self._streams = RenderWorker(world.bench, world.options, self._on_rendered, "streams")
        self._token = session.liveliness().declare_token(bus.key(SIM_ALIVE_TOKEN))
        self._anchor_wall = time.monotonic()
        self._anchor_sim = world.time_s
        self._next_camera = 0.0
        self._next_info = 0.0

    def wait_ready(self, timeout_s: float) -> bool:
        """Block until both render workers are up; False on timeout."""
        end = time.monotonic() + timeout_s
        return all(w.wait_ready(max(0.0, end - time.monotonic())) for w in (self._windows, self._streams))

    # ------------------------------------------------------------------ commands
    def _drop(self, key: str, reason: str) -> None:
        self.dropped[key] += 1
        self.last_reason = f"{key}: {reason}"
        log.warning("dropped %s: %s", key, reason)

    def _execute(self, arm_name: str, command: str, payload: bytes) -> CommandResult:
        arm = self.arms[arm_name]
        if command == "state_command":
            text = decode(payload, STRING_STAMPED).string
            if text not in ("enable", "disable", "home", "hold"):
                return CommandResult(False, f"unknown state command {text!r}")
            if text == "home":
                return arm.move_jp(self.world.arms[arm_name].home)
            if text == "hold":
                return arm.hold()
            self.enabled[arm_name] = text == "enable"
            return CommandResult(True)
        if not self.enabled[arm_name]:
            return CommandResult(False, "arm is disabled")
        if command in ("servo_jp", "move_jp"):
            q = rc.positions_from_joint_state(decode(payload, JOINT_STATE), 6)
            return arm.servo_jp(q) if command == "servo_jp" else arm.move_jp(q)
        if command in ("jaw/servo_jp", "jaw/move_jp"):
            (angle,) = rc.positions_from_joint_state(decode(payload, JOINT_STATE), 1)
            return arm.jaw_move(float(angle))
        msg = decode(payload, POSE_STAMPED)
        T = rc.T_from_pose(msg.pose)
        frame = msg.header.frame_id
        if frame == f"{arm_name}_base":
            T = arm.T_world_base @ T
        elif frame not in ("", "world"):
            return CommandResult(False, f"unknown frame_id {frame!r}; expected world or {arm_name}_base")
        return arm.servo_cp(T) if command == "servo_cp" else arm.move_cp(T)

    def _poll_commands(self) -> None:
        for key, arm_name, command, sub in self._subs:
            while (sample := sub.try_recv()) is not None:
                try:
                    result = self._execute(arm_name, command, sample.payload.to_bytes())
                except HoustonError as exc:
                    result = CommandResult(False, str(exc))
                if result.accepted:
                    self.accepted[key] += 1
                    self._busy_pending[arm_name] = command != "state_command"
                else:
                    self._drop(key, result.reason)

    # ------------------------------------------------------------------ services
    def _poll_queries(self) -> None:
        for name, queryable in self._queryables.items():
            while (query := queryable.try_recv()) is not None:
                try:
                    if name == "sim/render":
                        self._render_window(query)
                    else:
                        self._serve(name, query)
                except Exception as exc:  # a bad request must never stop the node
                    log.warning("service %s failed: %s", name, exc)
                    query.reply_err(str(exc).encode())
                    query.drop()

    def _sim_reply(self, ok: bool, reason: str = "", idle: bool = False) -> Any:
        return msg_class("houston_msgs/msg/SimReply")(
            ok=ok, reason=reason, sim_time_s=self.world.time_s, idle=idle
        )

    def _step(self, duration_s: float, until_idle: str) -> bool:
        """Advance time by `duration_s` in whole physics steps or, with `until_idle` an arm's
        name, until that arm is still (at most that long); whether it is still after."""
        if not (np.isfinite(duration_s) and 0 <= duration_s <= MAX_STEP_S):
            raise HoustonError(f"step duration must be within 0..{MAX_STEP_S:g} s, got {duration_s}")
        if not until_idle:
            self.world.step(round(duration_s / self.world.dt_s))
            return True
        if until_idle not in self.arms:
            raise HoustonError(f"until_idle: unknown arm {until_idle!r}; expected one of {sorted(self.arms)}")
        arm = self.arms[until_idle]
        return self.world.run_until(lambda: not arm.is_moving(), duration_s)

    def _serve(self, name: str, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        if name == "sim/reset":
            try:
                req = decode(payload, "houston_msgs/msg/SimReset")
                self.world.reset(
                    int(req.config_id), needle_id=int(req.needle_id), seed=int(req.seed), giver=req.giver
                )
                self._reanchor()
                self.enabled = dict.fromkeys(self.arms, True)
                _reply(query, self._sim_reply(True))
            except HoustonError as exc:
                _reply(query, self._sim_reply(False, str(exc)))
            self._publish_state()
        elif name == "sim/step":
            # Commands sent before the step are in their queues by now (one session, in order):
            # they act before time passes, so a lockstep client's trial does not depend on when
            # this node's thread last polled them.
            self._poll_commands()
            try:
                request = decode(payload, "houston_msgs/msg/SimStep")
                idle = self._step(float(request.duration_s), request.until_idle)
                self._reanchor()
                self._publish_state()
                _reply(query, self._sim_reply(True, idle=idle))
            except HoustonError as exc:
                _reply(query, self._sim_reply(False, str(exc)))
        elif name == "sim/plate":
            try:
                req = decode(payload, "houston_msgs/msg/SimPlate")
                if not req.arm:
                    self.world.release_plate()
                else:
                    target = CharucoTarget(
                        int(req.squares_x),
                        int(req.squares_y),
                        float(req.square_m),
                        float(req.marker_m),
                        req.dictionary,
                    )
                    self.world.hold_plate(req.arm, target, nominal_T_tool_target(target))
                _reply(query, self._sim_reply(True))
            except HoustonError as exc:
                _reply(query, self._sim_reply(False, str(exc)))
        elif name == "sim/ground_truth":
            _reply(query, self._ground_truth_msg())
        elif name == "sim/diagnostics":
            keys = sorted(set(self.accepted) | set(self.dropped))
            _reply(
                query,
                msg_class("houston_msgs/msg/NodeDiagnostics")(
                    header=rc.header(self.world.time_s),
                    keys=keys,
                    accepted=np.array([self.accepted[k] for k in keys], dtype=np.uint32),
                    dropped=np.array([self.dropped[k] for k in keys], dtype=np.uint32),
                    last_reason=self.last_reason,
                ),
            )

    def _render_window(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        request = decode(payload, "houston_msgs/msg/RenderRequest")
        if request.camera not in self.world.cameras:
            raise HoustonError(
                f"unknown camera {request.camera!r}; expected one of {sorted(self.world.cameras)}"
            )
        model = self.world.cameras[request.camera]
        roi = render_roi(request, model.width, model.height)
        request_id = next(self._request_ids)
        with self._pending_lock:
            self._pending[request_id] = query
        self._windows.submit(WindowJob(request_id, self.world.snapshot(), request.camera, roi))

    def _on_rendered(self, done: Done) -> None:
        """A worker finished a job (on its reader thread): reply to the query, or publish."""
        if isinstance(done, StreamDone):
            for key, payload in done.payloads.items():
                self._pubs[key].put(payload)
            return
        assert isinstance(done, WindowDone)
        with self._pending_lock:
            query = self._pending.pop(done.request_id, None)
        if query is None:
            return
        if done.error:
            query.reply_err(done.error.encode())
        else:
            query.reply(query.key_expr, done.payload)
        query.drop()

    def _ground_truth_msg(self) -> Any:
        w = self.world
        names = list(w.arms)
        return msg_class("houston_msgs/msg/SimGroundTruth")(
            header=rc.header(w.time_s, "world"),
            holders=list(w.holders),
            needle_pose=rc.pose_msg(w.T_world_needle()),
            tool_names=names,
            tool_poses=[rc.pose_msg(w.T_world_tool_true(n)) for n in names],
            config_id=w.configuration.config_id if w.configuration else 0,
            needle_id=w.needle_id,
        )

    # ------------------------------------------------------------------ publishing
    def _put(self, key: str, message: Any) -> None:
        self._pubs[key].put(encode(message))

    def _publish_state(self) -> None:
        t = self.world.time_s
        for name, arm in self.arms.items():
            q = arm.measured_jp()
            T_base = self.world.kinematics.forward(q)
            T_world = arm.T_world_base @ T_base
            self._put(MEASURED_JS.for_arm(name), rc.joint_state_msg(JOINT_NAMES, q, t))
            self._put(SETPOINT_JS.for_arm(name), rc.joint_state_msg(JOINT_NAMES, arm.setpoint_jp(), t))
            self._put(MEASURED_CP.for_arm(name), rc.pose_stamped_msg(T_world, t, "world"))
            self._put(LOCAL_MEASURED_CP.for_arm(name), rc.pose_stamped_msg(T_base, t, f"{name}_base"))
            self._put(SETPOINT_CP.for_arm(name), rc.pose_stamped_msg(arm.setpoint_cp(), t, "world"))
            jaw = rc.joint_state_msg(("jaw",), np.array([arm.jaw_measured()]), t)
            self._put(JAW_MEASURED_JS.for_arm(name), jaw)
            busy = arm.is_moving() or self._busy_pending[name]
            self._busy_pending[name] = False
            state = "ENABLED" if self.enabled[name] else "DISABLED"
            self._put(OPERATING_STATE_KEY.for_arm(name), rc.operating_state_msg(state, busy, t))
        Clock = msg_class("rosgraph_msgs/msg/Clock")
        self._put(CLOCK.name, Clock(clock=rc.header(t).stamp))

    def _publish_cameras(self, now: float) -> None:
        t = self.world.time_s
        if now >= self._next_info:
            self._next_info = now + 1.0 / self.config.camera_info_rate_hz
            for camera in CAMERA_TOPICS:
                self._put(info_key(camera), rc.camera_info_msg(self.world.cameras[camera].info, t))
        if now < self._next_camera or self._streams.in_flight:
            return
        depth = _matching(self._pubs[STEREO_DEPTH.name])
        cameras = tuple(c for c in CAMERA_TOPICS if _matching(self._pubs[image_key(c)]))
        if cameras or depth:
            self._next_camera = now + 1.0 / self.config.camera_rate_hz
            self._streams.submit(StreamJob(self.world.snapshot(), cameras, depth))

    # ------------------------------------------------------------------ time
    def _reanchor(self) -> None:
        self._anchor_wall = time.monotonic()
        self._anchor_sim = self.world.time_s

    def _advance(self, now: float) -> None:
        if self.config.realtime_factor == 0:
            return
        target = self._anchor_sim + (now - self._anchor_wall) * self.config.realtime_factor
        lag = target - self.world.time_s
        if lag > self.config.max_catch_up_s:
            # Rendering or a slow machine put us behind: slow the sim down rather than spiral.
            lag = self.config.max_catch_up_s
            self._anchor_sim = self.world.time_s + lag
            self._anchor_wall = now
        steps = int(lag / self.world.dt_s)
        if steps > 0:
            self.world.step(steps)

    def tick(self) -> None:
        """One round: commands, services, time, publications."""
        self._poll_commands()
        self._poll_queries()
        now = time.monotonic()
        self._advance(now)
        self._publish_state()
        self._publish_cameras(now)

    def run(self, stop: threading.Event) -> None:
        """Tick at `state_rate_hz` until `stop` is set."""
        period = 1.0 / self.config.state_rate_hz
        self._reanchor()
        next_tick = time.monotonic()
        while not stop.is_set():
            self.tick()
            next_tick = max(next_tick + period, time.monotonic() - period)
            stop.wait(max(0.0, next_tick - time.monotonic()))

    def close(self) -> None:
        """Withdraw the liveliness token and stop the render workers."""
        self._token.undeclare()
        workers = (self._windows, self._streams)
        for worker in workers:
            worker.request_stop()
        for worker in workers:
            worker.close()
        with self._pending_lock:
            for query in self._pending.values():
                query.reply_err(b"the simulator node stopped")
                query.drop()
            self._pending.clear()


# How often (s) a node that exits with its parent looks whether the parent is still there.
PARENT_WATCH_S = 0.5


def _stop_without_parent(stop: threading.Event) -> None:
    """Set `stop` once this process's parent is gone (it is then reparented): a console killed
    with SIGKILL cannot stop its node, so the node stops itself."""
    import os

    parent = os.getppid()
    while not stop.wait(PARENT_WATCH_S):
        if os.getppid() != parent:
            stop.set()


def serve_forever(world: SimWorld, bus: BusConfig, config: NodeConfig) -> None:
    """Open the bus, run a SimNode until SIGINT or SIGTERM (at any moment, startup included),
    then withdraw from the bus and stop the render workers."""
    import signal

    from houston.server.bus.zenoh_session import open_session

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    if config.exit_with_parent:
        threading.Thread(
            target=_stop_without_parent, args=(stop,), name="houston-parent-watch", daemon=True
        ).start()
    session = open_session(bus)
    node = SimNode(world, session, bus, config)
    try:
        where = ", ".join(bus.listen + bus.connect)
        print(
            f"houston sim: on {where}, realtime factor {config.realtime_factor:g}; Ctrl-C stops", flush=True
        )
        node.run(stop)
    finally:
        node.close()
        session.close()
