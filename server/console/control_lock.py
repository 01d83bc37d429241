"""Who may act in the console: one browser holds control at a time (`ControlLock`, the control
button's `control_label`), the others watch; and the share link the console never opens
(`ShareRefused`)."""

from __future__ import annotations

from dataclasses import dataclass

from houston.core.errors import HoustonError

__all__ = ["TAKE_CONTROL", "ControlLock", "ShareRefused", "control_label"]


class ShareRefused(HoustonError):
    """The console never opens a public share link."""


TAKE_CONTROL = "Take control"


def control_label(holder: int | None) -> str:
    """The control button's text: take it while nobody holds control, else who holds it."""
    return TAKE_CONTROL if holder is None else f"Release control (browser {holder} holds it)"


@dataclass
class ControlLock:
    """Which browser (client id) may act; None: nobody yet."""

    holder: int | None = None

    def take(self, client_id: int) -> bool:
        if self.holder in (None, client_id):
            self.holder = client_id
            return True
        return False

    def release(self, client_id: int) -> None:
        if self.holder == client_id:
            self.holder = None

    def allows(self, client_id: int | None) -> bool:
        return client_id is not None and self.holder == client_id
