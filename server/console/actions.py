"""What a console tab may do besides laying out its controls: act for a browser (only the one
that holds control; a refused or failed action tells that browser why) and tell a browser
something. The app provides both (it holds the control lock); the tabs share one `Actions`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import viser

__all__ = ["Actions"]


@dataclass(frozen=True)
class Actions:
    """`act(client_id, fn)`: run `fn` if that browser holds control, True if it ran and did not
    fail. `tell(client_id, title, body)`: a notification to that browser."""

    act: Callable[[int | None, Callable[[], object]], bool]
    tell: Callable[[int | None, str, str], None]

    def on(self, action: Callable[[], object]) -> Callable[[viser.GuiEvent], None]:
        """A GUI callback that acts for the browser that sent the event."""

        def callback(event: viser.GuiEvent) -> None:
            self.act(event.client_id, action)

        return callback
