"""The console's Label tab: move the receiver one step along an axis and label the crop (the
arrow buttons or the arrow keys), undo the last label, show the receiver's crops; then Teach:
train the receiver's grasp policies on the labels, put them to work, go back."""

from __future__ import annotations

import functools

import viser

from houston.control.crops import AXES
from houston.control.grasp_train_config import GraspTrainConfig
from houston.server.console.actions import Actions
from houston.server.console.headless import HeadlessConsole
from houston.server.console.scene import waiting_panel
from houston.server.console.teaching import TrainingProgress

__all__ = ["ARROWS", "HOTKEYS", "TRAIN_HINT", "LabelTab"]

ARROWS = {"←": ("x", -1), "→": ("x", 1), "↑": ("y", 1), "↓": ("y", -1)}
HOTKEYS = {"arrowleft": "←", "arrowright": "→", "arrowup": "↑", "arrowdown": "↓"}
TRAIN_HINT = (
    "Train the receiver's pi_x and pi_y on the demonstrations labelled so far (as houston train "
    "grasp does), in the background; Stop ends it and changes nothing."
)


def training_line(progress: TrainingProgress) -> str:
    """A training's line while it runs, or how it ended before its result."""
    done = f"{progress.done} of {progress.total} member epochs"
    if progress.ended:
        return f"training {progress.arm} {progress.ended} (after {done})"
    return f"training {progress.arm}: {done}"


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
            axis: gui.add_image(
                waiting_panel(f"crop {axis}: Show the receiver's crops"), label=f"crop {axis}"
            )
            for axis in AXES
        }
        self.action_buttons = [undo, refresh]
        with gui.add_folder("Teach"):
            self.epochs = gui.add_number("Epochs", GraspTrainConfig.epochs, min=1, max=100, step=1)
            train = gui.add_button("Train", hint=TRAIN_HINT)
            train.on_click(actions.on(lambda: session.train(int(self.epochs.value))))
            self.training_progress = gui.add_progress_bar(0.0, visible=False)
            self.training_md = gui.add_markdown("")
            use = gui.add_button(
                "Use these weights", hint="put the trained policies to work, between handovers"
            )
            use.on_click(actions.on(session.use_weights))
            restore = gui.add_button("Restore the previous weights")
            restore.on_click(actions.on(session.restore_weights))
            self.action_buttons += [train, use, restore]

    def show_training(self, progress: TrainingProgress | None, in_use: str) -> None:
        """A training's progress, then the new policies' held-out accuracy beside the ones in use."""
        self.training_progress.visible = (
            progress is not None and progress.result is None and not progress.ended
        )
        if progress is None:
            self.training_md.content = f"grasp policies in use: {in_use}"
            return
        self.training_progress.value = 100.0 * progress.done / max(1, progress.total)  # type: ignore[misc]  # viser defines value's setter apart
        lines = progress.result.lines() if progress.result is not None else [training_line(progress)]
        self.training_md.content = "\n\n".join([*lines, f"grasp policies in use: {in_use}"])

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
