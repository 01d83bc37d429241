"""The simulator node's pace and publication rates (`NodeConfig`), which `houston sim` takes as
its options; light, so the CLI reads it before pybullet and zenoh load."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import tyro

from houston.core.errors import ConfigError

__all__ = ["MAX_REALTIME_FACTOR", "NodeConfig"]

MAX_REALTIME_FACTOR = 100.0


@dataclass(frozen=True)
class NodeConfig:
    """Pace and publication rates of the node.

    `realtime_factor`: simulated seconds per wall second (0: paused, only `sim/step` advances
    time). Rates are in Hz of wall time; full camera images are rendered only while subscribed,
    at `camera_rate_hz` or as fast as the stream worker manages, whichever is slower.
    """

    realtime_factor: float = 1.0
    """simulated s per wall s, 0..100 (0: paused; only sim/step advances time)"""
    camera_rate_hz: float = 10.0
    """camera publication rate in Hz, > 0"""
    exit_with_parent: bool = False
    """stop when the process that started this node is gone (a console or bench killed outright)"""
    state_rate_hz: tyro.conf.Suppress[float] = 125.0
    camera_info_rate_hz: tyro.conf.Suppress[float] = 1.0
    max_catch_up_s: tyro.conf.Suppress[float] = 0.1

    def __post_init__(self) -> None:
        if not (np.isfinite(self.realtime_factor) and 0 <= self.realtime_factor <= MAX_REALTIME_FACTOR):
            raise ConfigError(
                f"--realtime-factor must be in 0..{MAX_REALTIME_FACTOR:g}, got {self.realtime_factor}"
            )
        for option, value in (
            ("camera-rate-hz", self.camera_rate_hz),
            ("state-rate-hz", self.state_rate_hz),
            ("camera-info-rate-hz", self.camera_info_rate_hz),
            ("max-catch-up-s", self.max_catch_up_s),
        ):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"--{option} must be a positive number, got {value}")
