"""A bench's target and whether a figure met it, printed the one way every bench prints it."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Target"]


@dataclass(frozen=True)
class Target:
    """What is promised (`what`, with its limit in words), what was measured (as text) and
    whether that met the promise."""

    what: str
    measured: str
    met: bool

    def line(self) -> str:
        """`target: WHAT: MEASURED, met` (or `missed`)."""
        return f"target: {self.what}: {self.measured}, {'met' if self.met else 'missed'}"
