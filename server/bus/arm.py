"""The arm client: one PSM over the bus (`BusArm`, the simulator node or a real dVRK through
zenoh-bridge-ros2dds), and `bus_arm`, the same behind the safety layer.

Joints (6,) are rad and m, the jaw rad, poses (4, 4) in the world frame (m). An arm whose
measured joints are stale on its `BusConnection` reports DISABLED and refuses commands.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.errors import BusUnavailable
from houston.core.interfaces import CommandResult, OperatingState
from houston.core.psm import PsmKinematics
from houston.core.safety import JOINT_NAMES, CommandLimits, SafeArm
from houston.core.transforms import rotation_angle
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import BusDecodeError, decode, msg_class
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import (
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
    STATE_COMMAND,
    BusKey,
)

__all__ = ["JAW_DONE_TOLERANCE_RAD", "SETTLED_SAMPLES", "BusArm", "bus_arm"]

# How close (rad) a measured jaw must come to its goal, or how far it must have moved, for a
# jaw motion to count as done: above the jaw encoder's offset and noise (the simulated one:
# `houston.sim.jaw_encoder`, about 1.5 deg and 0.5 deg).
JAW_DONE_TOLERANCE_RAD = 0.05

# After this many operating-state samples since a command was sent, an idle arm has done what
# it will do with it: the node takes commands at the start of its next tick and reports busy
# while it moves, so a command it refused, or a motion it clipped short of the goal, ends the
# wait here instead of at its timeout.
SETTLED_SAMPLES = 5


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
