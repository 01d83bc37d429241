"""The simulator's services over the bus (`BusSimControl`, the node's `sim/` queryables: reset,
step, the calibration plate, ground truth, the clock, diagnostics): for the scorer and the
lockstep rig, never the controller.

Times are simulated seconds (the node's clock key and its replies); timeouts are wall seconds.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Protocol

from houston.core.calibration_target import CharucoTarget
from houston.core.errors import BusUnavailable, ConfigError, HoustonError
from houston.core.rig import GroundTruth
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, msg_class
from houston.server.bus.connection import BusConnection, header_stamp_s
from houston.server.bus.keys import CLOCK

__all__ = ["BusSimControl"]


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
