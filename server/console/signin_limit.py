"""How many failed sign-ins one remote address may make (`SignInLimit`) and the count of them
(`SignInLimiter`): after `failures` within `window_s` seconds, every sign-in from that address is
refused unchecked for `lockout_s` seconds, right credentials included (a guesser learns nothing
while locked out)."""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from houston.core.errors import ConfigError

__all__ = ["MAX_ADDRESSES", "SignInLimit", "SignInLimiter"]

# Most remote addresses whose failures are remembered at once (the oldest are forgotten first),
# so a flood from many addresses cannot grow the table without bound.
MAX_ADDRESSES = 4096


@dataclass(frozen=True)
class SignInLimit:
    """`failures` failed sign-ins (>= 1) from one address within `window_s` seconds (> 0) lock it
    out for `lockout_s` seconds (> 0)."""

    failures: int = 5
    window_s: float = 60.0
    lockout_s: float = 60.0

    def __post_init__(self) -> None:
        if self.failures < 1:
            raise ConfigError(f"sign-in limit: failures must be >= 1, got {self.failures}")
        for name in ("window_s", "lockout_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"sign-in limit: {name} must be a positive number of seconds, got {value}")


@dataclass
class _Address:
    failed_at: deque[float] = field(default_factory=deque)  # monotonic s, within the window
    locked_until: float = -math.inf


class SignInLimiter:
    """Failed sign-ins per remote address under `limit`; `clock` gives seconds (monotonic).
    Used from one thread (the gate's event loop)."""

    def __init__(self, limit: SignInLimit, clock: Callable[[], float] = time.monotonic) -> None:
        self.limit = limit
        self._clock = clock
        self._addresses: dict[str, _Address] = {}

    def locked(self, address: str) -> bool:
        """Whether sign-ins from `address` are refused unchecked now."""
        entry = self._addresses.get(address)
        return entry is not None and self._clock() < entry.locked_until

    def recent_failures(self, address: str) -> int:
        """Failed sign-ins from `address` within the window."""
        entry = self._addresses.get(address)
        if entry is None:
            return 0
        self._forget_old(entry, self._clock())
        return len(entry.failed_at)

    def fail(self, address: str) -> bool:
        """Count a failed sign-in from `address`; whether that locked it out (just now)."""
        now = self._clock()
        entry = self._addresses.pop(address, None) or _Address()
        self._addresses[address] = entry  # now the newest
        while len(self._addresses) > MAX_ADDRESSES:
            del self._addresses[next(iter(self._addresses))]
        self._forget_old(entry, now)
        entry.failed_at.append(now)
        if len(entry.failed_at) >= self.limit.failures and now >= entry.locked_until:
            entry.locked_until = now + self.limit.lockout_s
            entry.failed_at.clear()
            return True
        return False

    def _forget_old(self, entry: _Address, now: float) -> None:
        while entry.failed_at and now - entry.failed_at[0] > self.limit.window_s:
            entry.failed_at.popleft()
