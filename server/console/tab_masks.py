"""The Masks tab: label the needle's mask on a lab's stereo snapshots (`MaskLabelSession`): the
pair's windows with the proposed mask over them, the arc's ends, moving and turning the circle,
a brush, accept, reject and undo. Every control only calls the session through `Actions`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from houston.perception.arc_label import IMAGES, Stroke
from houston.server.console.actions import Actions
from houston.server.datasets.mask_labels import MaskLabelSession

__all__ = ["MOVE_STEP_M", "TURN_STEP_DEG", "MasksTab", "overlay"]

MOVE_STEP_M = 0.0005  # one press of a move button
TURN_STEP_DEG = 2.0  # one press of a turn button
SHOWN_SCALE = 2  # the windows are shown this many times larger, nearest-neighbour
MASK_RGB = (255, 40, 40)
# Moves in the left camera's frame (x right, y down, z away) and turns about the circle's own
# in-plane axes, by button.
MOVES = {
    "←": (-1, 0, 0),
    "→": (1, 0, 0),
    "↑": (0, -1, 0),
    "↓": (0, 1, 0),
    "nearer": (0, 0, -1),
    "farther": (0, 0, 1),
}
TURNS = ("tilt +", "tilt −", "roll +", "roll −")


def overlay(rgb: np.ndarray, mask: np.ndarray, scale: int = SHOWN_SCALE) -> np.ndarray:
    """(H·scale, W·scale, 3) uint8: the image with the mask's pixels in MASK_RGB, enlarged."""
    out = rgb.copy()
    out[mask] = MASK_RGB
    return np.repeat(np.repeat(out, scale, axis=0), scale, axis=1)


def _blank() -> np.ndarray:
    return np.full((96, 128, 3), 128, np.uint8)


class MasksTab:
    """The Masks tab's controls and images, bound to one labelling session."""

    def __init__(
        self,
        gui: viser.GuiApi,
        session: MaskLabelSession,
        actions: Actions,
        snapshot: Callable[[Callable[[object], None]], None] | None = None,
    ) -> None:
        """`snapshot(then)`, where the page is the console's: save the cameras' pair among the
        snapshots, then call `then` (the tab lists them again)."""
        self.session, self.actions = session, actions
        self.status_md = gui.add_markdown("")
        if snapshot is not None:
            take = gui.add_button("Snapshot the stereo pair")
            take.on_click(actions.on(lambda: snapshot(self._saved)))
        self.images = {name: gui.add_image(_blank(), label=f"{name} window") for name in IMAGES}
        decide = gui.add_button_group("Decide", ("Accept", "Reject", "Undo"))
        decide.on_click(self._on_decide)
        with gui.add_folder("The arc's ends (deg)"):
            self.start = gui.add_slider("start", -360.0, 360.0, 1.0, 0.0)
            self.end = gui.add_slider("end", -360.0, 360.0, 1.0, 180.0)
            ends = gui.add_button("Set the ends")
            ends.on_click(actions.on(self._set_ends))
        with gui.add_folder("Move or turn the circle"):
            self.move_buttons = gui.add_button_group(f"move {MOVE_STEP_M * 1e3:g} mm", tuple(MOVES))
            self.move_buttons.on_click(self._on_move)
            self.turn_buttons = gui.add_button_group(f"turn {TURN_STEP_DEG:g}°", TURNS)
            self.turn_buttons.on_click(self._on_turn)
        with gui.add_folder("Brush"):
            self.brush_image = gui.add_dropdown("image", IMAGES, initial_value=IMAGES[0])
            self.brush_u = gui.add_number("u (px)", 0.0, step=1.0)
            self.brush_v = gui.add_number("v (px)", 0.0, step=1.0)
            self.brush_r = gui.add_slider("radius (px)", 0.0, 10.0, 0.5, 1.0)
            self.brush_buttons = gui.add_button_group("brush", ("Paint", "Erase"))
            self.brush_buttons.on_click(self._on_brush)
        self.decide = decide
        self.show()

    def _on_decide(self, event: viser.GuiEvent) -> None:
        choice = self.decide.value
        action = {"Accept": self.session.accept, "Reject": self.session.reject, "Undo": self.session.undo}[
            choice
        ]
        self.actions.act(event.client_id, lambda: self._then_show(action))

    def _saved(self, _folder: object) -> None:
        self.session.rescan()
        self.show()

    def _on_move(self, event: viser.GuiEvent) -> None:
        self.actions.act(event.client_id, lambda: self._move(self.move_buttons.value))

    def _on_turn(self, event: viser.GuiEvent) -> None:
        self.actions.act(event.client_id, lambda: self._turn(self.turn_buttons.value))

    def _on_brush(self, event: viser.GuiEvent) -> None:
        self.actions.act(event.client_id, lambda: self._brush(self.brush_buttons.value == "Paint"))

    def _then_show(self, action: Callable[[], object]) -> None:
        try:
            action()
        finally:
            self.show()

    def _set_ends(self) -> None:
        self._then_show(
            lambda: self.session.drag_ends(np.radians(self.start.value), np.radians(self.end.value))
        )

    def _move(self, button: str) -> None:
        self._then_show(lambda: self.session.move(np.asarray(MOVES[button], float) * MOVE_STEP_M))

    def _turn(self, button: str) -> None:
        def turn() -> None:
            arc = self.session.arc()
            axis = arc.x_axis if button.startswith("tilt") else np.cross(arc.normal, arc.x_axis)
            sign = 1.0 if button.endswith("+") else -1.0
            self.session.turn(axis, sign * np.radians(TURN_STEP_DEG))

        self._then_show(turn)

    def _brush(self, paint: bool) -> None:
        point = ((float(self.brush_u.value) / SHOWN_SCALE, float(self.brush_v.value) / SHOWN_SCALE),)
        stroke = Stroke(str(self.brush_image.value), point, float(self.brush_r.value), paint)
        self._then_show(lambda: self.session.stroke(stroke))

    def show(self) -> None:
        """Redraw the images, the ends' sliders and the status from the session."""
        session = self.session
        tally = session.store.tally()
        if session.done or session.pair is None:
            self.status_md.content = f"**{session.status()}**  \n{tally.line()}"
            for handle in self.images.values():
                handle.image = _blank()
            return
        masks = session.masks()
        rgbs = (session.pair.rgb_left, session.pair.rgb_right)
        for handle, rgb, mask in zip(self.images.values(), rgbs, masks, strict=True):
            handle.image = overlay(rgb, mask)
        draft = session.draft
        proposed = (
            "the network's circle"
            if session.proposal and session.proposal.arc
            else "the network's mask (no circle)"
        )
        self.status_md.content = (
            f"**{session.status()}**  \nproposed: {proposed}; "
            f"{draft.actions if draft else 0} edit(s) on this pair  \n{tally.line()}"
        )
        if draft is not None and draft.arc is not None:
            self.start.value = float(np.degrees(draft.arc.start_rad))  # type: ignore[misc]  # viser defines value's setter apart
            self.end.value = float(np.degrees(draft.arc.end_rad))  # type: ignore[misc]  # viser defines value's setter apart
