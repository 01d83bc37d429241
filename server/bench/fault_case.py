"""One case of the fault suite as it is reported: its name, whether it held, its figures."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class FaultResult:
    """One case: its name, whether it held, and what was measured (name -> value as text)."""

    name: str
    passed: bool
    figures: dict[str, str] = field(default_factory=dict)
