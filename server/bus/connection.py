"""The bus connection: one zenoh session's view of the simulator node or robot, the latest sample
of each subscribed key, the node's liveliness, and publishing and queries.

A key with no sample for `STALE_AFTER_S` (s, wall clock) is stale, and nothing is fresh while the
simulator node's liveliness token is gone: the client notices within about a second that the node
went away (its token disappears, or its data stops); zenoh reconnects by itself when it returns.
Header stamps are the simulated (or robot) time in seconds.
"""

from __future__ import annotations

import struct
import threading
import time
from typing import Any

import zenoh

from houston.core.errors import BusUnavailable
from houston.server.bus.cdr import decode, encode
from houston.server.bus.keys import SIM_ALIVE_TOKEN
from houston.server.bus.zenoh_session import BusConfig

__all__ = ["STALE_AFTER_S", "STAMP_RESOLUTION_S", "BusConnection", "header_stamp_s"]

_Sample = tuple[bytes, float, int]  # payload, monotonic receive time, sequence number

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
