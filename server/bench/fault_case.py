"""The fault suite's settings (`FaultConfig`, which `houston bench faults` takes as its options) and
one case as it is reported (`FaultResult`: its name, whether it held, its figures)."""

from __future__ import annotations

from dataclasses import dataclass, field

from houston.core.errors import ConfigError

__all__ = ["FaultConfig", "FaultResult"]


@dataclass(frozen=True)
class FaultResult:
    """One case: its name, whether it held, and what was measured (name -> value as text)."""

    name: str
    passed: bool
    figures: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class FaultConfig:
    """How hard each case pushes: samples per bus key, kills of eval, of collect and of the
    console's labeller (0: not run), garbage websocket messages, handovers of the soak (0: not
    run)."""

    fuzz_per_key: int = 1000
    """malformed samples on each bus command and query key, >= 1"""
    eval_kills: int = 10
    """kill -9 of houston eval at random moments, >= 1"""
    collect_kills: int = 20
    """kill -9 of houston collect at random moments, >= 1"""
    labeller_kills: int = 20
    """kill -9 of houston console while a browser labels (about 30 s each), >= 0 (0: not run)"""
    flood_messages: int = 1000
    """malformed websocket messages sent to the console, >= 1"""
    soak_handovers: int = 200
    """consecutive handovers of the soak (about 12 s each), >= 0 (0: no soak)"""
    seed: int = 0
    """random seed, an integer >= 0"""

    def __post_init__(self) -> None:
        for option, value, low in (
            ("fuzz-per-key", self.fuzz_per_key, 1),
            ("eval-kills", self.eval_kills, 1),
            ("collect-kills", self.collect_kills, 1),
            ("flood-messages", self.flood_messages, 1),
            ("seed", self.seed, 0),
            ("soak-handovers", self.soak_handovers, 0),
            ("labeller-kills", self.labeller_kills, 0),
        ):
            if value < low:
                raise ConfigError(f"--{option} must be >= {low}, got {value}")
