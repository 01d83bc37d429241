"""Typed errors; every error HOUSTON raises on purpose derives from `HoustonError`."""

from __future__ import annotations

__all__ = [
    "BusUnavailable",
    "CalibrationError",
    "CommandRejected",
    "ConfigError",
    "HoustonError",
    "IKError",
    "Interrupted",
    "Stopped",
]


class HoustonError(Exception):
    """Root of all HOUSTON errors."""


class ConfigError(HoustonError):
    """A configuration value or file is invalid; the message names the field."""


class CommandRejected(HoustonError):
    """A robot command was refused by the safety checks; `reason` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class CalibrationError(HoustonError):
    """A camera calibration cannot be used (no baseline, mismatched focal lengths, ...), or an
    arm-to-camera registration cannot be made or trusted (too few poses, residuals too large)."""


class IKError(HoustonError):
    """Inverse kinematics found no acceptable solution."""


class BusUnavailable(HoustonError):
    """The bus peer (simulator node or robot) did not answer or sent no data."""


class Stopped(HoustonError):
    """A stop request interrupted the work; the arms hold where they were."""


class Interrupted(HoustonError):
    """Ctrl-C or SIGTERM stopped a command (its exit status is 130)."""
