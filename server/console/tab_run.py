"""The console's Run tab: the episode (configuration, needle, seed, giver), the method picker,
the phase and handover buttons, and the images the controller last saw."""

from __future__ import annotations

import functools

import numpy as np
import viser

from houston.control.methods import METHOD_NAMES, METHODS
from houston.server.console.actions import Actions
from houston.server.console.session import ConsoleSession

ACTIONS = {"Acquire": "acquire", "Present": "present", "Position": "position", "Grasp": "grasp"}
METHOD_HINT = "; ".join(f"{m.name}: {m.description}" for m in METHODS.values())


class RunTab:
    """The Run tab's controls; every button only enqueues a session action (with control)."""

    def __init__(self, gui: viser.GuiApi, session: ConsoleSession, actions: Actions) -> None:
        self.session, self.actions = session, actions
        on = actions.on
        self.config_id = gui.add_number("Configuration", 0, min=0, max=27, step=1)
        self.needle_id = gui.add_dropdown("Needle", ("1", "2", "3", "4"), initial_value="1")
        self.seed = gui.add_number("Seed", 0, min=0, step=1)
        self.giver = gui.add_dropdown("Giver", tuple(session.rig.arms), initial_value="PSM1")
        self.method = gui.add_dropdown(
            "Method", METHOD_NAMES, initial_value=session.status().method, hint=METHOD_HINT
        )
        self.method.on_update(self._on_method)
        reset = gui.add_button("Reset")
        reset.on_click(
            on(
                lambda: session.reset(
                    int(self.config_id.value),
                    int(self.needle_id.value),
                    int(self.seed.value),
                    self.giver.value,
                )
            )
        )
        self.action_buttons = [reset]
        for label, phase in ACTIONS.items():
            button = gui.add_button(label)
            button.on_click(on(functools.partial(session.run_phase, phase)))
            self.action_buttons.append(button)
        full = gui.add_button("Full handover")
        full.on_click(on(lambda: session.handover(1)))
        self.count = gui.add_number("Handovers", 10, min=1, max=50, step=1)
        many = gui.add_button("Run N handovers")
        many.on_click(on(lambda: session.handover(int(self.count.value))))
        grid = gui.add_button("Run grid")
        grid.on_click(on(lambda: session.grid(int(self.needle_id.value), int(self.seed.value))))
        self.action_buttons += [full, many, grid]
        self.camera_images = {  # camera name -> its last window, with the circle and crops drawn
            "stereo_left": gui.add_image(np.zeros((192, 256, 3), np.uint8), label="stereo left"),
            "overhead": gui.add_image(np.zeros((200, 70, 3), np.uint8), label="overhead"),
        }

    def _on_method(self, event: viser.GuiEvent) -> None:
        """Switch the method (with control); a refused switch puts the picker back."""
        name = self.method.value
        if name != self.session.status().method and not self.actions.act(
            event.client_id, lambda: self.session.set_method(name)
        ):
            self.method.value = self.session.status().method  # type: ignore[misc]  # viser defines value's setter apart
