"""Whether this process has been sent SIGINT or SIGTERM. A signal belongs to the process, so the
latch does too: `houston`'s entry point notes every interrupt before it raises, so an interrupt
that a library swallowed while modules were still loading (a bare `except:` around an import
catches KeyboardInterrupt) is not lost: the console looks here before it serves."""

from __future__ import annotations

import signal

from houston.core.errors import Interrupted

__all__ = ["interrupt_noted", "note_interrupt", "raise_if_interrupted"]

_NAMES: list[str] = []


def note_interrupt(signum: int) -> None:
    """Remember that signal `signum` came."""
    _NAMES.append(signal.Signals(signum).name)


def interrupt_noted() -> str | None:
    """The first signal noted (its name, e.g. SIGINT), or None."""
    return _NAMES[0] if _NAMES else None


def raise_if_interrupted() -> None:
    """Interrupted, naming the signal, if one was noted."""
    if (name := interrupt_noted()) is not None:
        raise Interrupted(f"stopped by {name}")
