"""The console's Label tab: move the receiver one step along an axis and label the crop (the
arrow buttons or the arrow keys), undo the last label, show the receiver's crops."""

from __future__ import annotations

import functools

import numpy as np
import viser

from houston.control.crops import AXES
from houston.server.console.actions import Actions
from houston.server.console.headless import HeadlessConsole

ARROWS = {"←": ("x", -1), "→": ("x", 1), "↑": ("y", 1), "↓": ("y", -1)}
HOTKEYS = {"arrowleft": "←", "arrowright": "→", "arrowup": "↑", "arrowdown": "↓"}


class LabelTab:
    """The Label tab's controls; an arrow only enqueues a session label (with control)."""

    def __init__(self, gui: viser.GuiApi, session: HeadlessConsole, actions: Actions) -> None:
        self.session, self.actions = session, actions
        self.label_md = gui.add_markdown("")
        self.arrows = gui.add_button_group("Move the receiver and label", tuple(ARROWS))
        self.arrows.on_click(self._on_arrow)
        undo = gui.add_button("Undo last label")
        undo.on_click(actions.on(session.undo_label))
        refresh = gui.add_button("Show the receiver's crops")
        refresh.on_click(actions.on(session.refresh_crops))
        self.crop_images = {
            axis: gui.add_image(np.zeros((20, 20, 3), np.uint8), label=f"crop {axis}") for axis in AXES
        }
        self.action_buttons = [undo, refresh]

    def bind_hotkeys(self, gui: viser.GuiApi) -> None:
        """The arrow keys as page-wide commands (the app binds them once every tab is built)."""
        for key, arrow in HOTKEYS.items():
            command = gui.add_command(f"label {arrow}", hotkey=key)  # type: ignore[arg-type]  # viser types hotkeys narrower than it accepts
            command.on_trigger(functools.partial(self._on_hotkey, arrow))

    def _on_hotkey(self, arrow: str, event: viser.GuiEvent) -> None:
        self._arrow(event.client_id, arrow)

    def _on_arrow(self, event: viser.GuiEvent) -> None:
        self._arrow(event.client_id, self.arrows.value)

    def _arrow(self, client_id: int | None, arrow: str) -> None:
        axis, direction = ARROWS[arrow]
        self.actions.act(client_id, lambda: self.session.label(axis, direction))
