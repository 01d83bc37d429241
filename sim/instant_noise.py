"""Random draws keyed to the simulated instant: the same trial, source and physics step give the
same draw however many times, and by whom, it is read.

A real encoder is sampled once per servo period; two reads within one period see one value, and
a reader that only watches (a recorder, the console, a second subscriber) cannot change what
the controller reads next. Drawing noise from a generator that advances per call would make
both false: every passive read would shift every later draw. Here a draw is a pure function of
its key (trial seed, arm, stream) and the world's step index (`SimWorld.step_index`).
"""

from __future__ import annotations

import numpy as np

from houston.core.errors import ConfigError

__all__ = ["InstantNoise"]


class InstantNoise:
    """Standard normal draws keyed to (`key`, step index); the last instant's draw is kept, so
    repeated reads within one physics step cost one generator."""

    def __init__(self, *key: int) -> None:
        if any(int(k) < 0 for k in key):
            raise ConfigError(f"noise key must be non-negative integers, got {key!r}")
        self._key = tuple(int(k) for k in key)
        self._last: tuple[int, int, np.ndarray] | None = None

    def normal(self, step_index: int, size: int) -> np.ndarray:
        """`size` independent N(0, 1) draws (size,) for the instant `step_index` (>= 0); a copy."""
        step = int(step_index)
        if step < 0:
            raise ConfigError(f"step index must be >= 0, got {step_index!r}")
        if self._last is None or self._last[:2] != (step, size):
            draw = np.random.default_rng([*self._key, step]).normal(size=size)
            self._last = (step, size, draw)
        return self._last[2].copy()

    def uniform(self, step_index: int, size: int, salt: int) -> np.ndarray:
        """`size` U(0, 1) draws (size,) for the instant `step_index`, in a stream of their own
        (`salt`, >= 0), not cached."""
        return np.random.default_rng([*self._key, int(salt), int(step_index)]).random(size)
