"""The console's Run tab: the episode (configuration, needle, seed, giver), the method picker,
the phase and handover buttons, the registration (Calibrate), and the images the controller last
saw."""

from __future__ import annotations

import functools

import numpy as np
import viser
from viser import uplot

from houston.control.calibrate import CAMERA_NAMES, CalibrationConfig
from houston.control.methods import METHOD_NAMES, METHODS
from houston.core.bench import ARM_NAMES
from houston.perception.hand_eye import MIN_POSES
from houston.server.console.actions import Actions
from houston.server.console.headless import HeadlessConsole
from houston.server.console.scene import side_by_side, waiting_panel
from houston.server.console.status import CalibrationProgress, ServoSample, Tally

__all__ = [
    "ACTIONS",
    "CALIBRATE_HINT",
    "CAMERA_PANELS",
    "METHOD_HINT",
    "RunTab",
    "calibration_markdown",
    "tally_markdown",
]

# The cameras the Run tab shows, by name, with their labels.
CAMERA_PANELS = {"stereo_left": "stereo left", "overhead": "overhead"}
ACTIONS = {"Acquire": "acquire", "Present": "present", "Position": "position", "Grasp": "grasp"}
METHOD_HINT = "; ".join(f"{m.name}: {m.description}" for m in METHODS.values())
CALIBRATE_HINT = (
    "Register the arm to the camera: the arm carries the ChArUco plate in its jaws (the simulator "
    "puts it there; on a robot clamp it first) to the poses, the camera finds its corners, and the "
    "bench file with the arm where the camera saw it is written. Stop halts it."
)


def tally_markdown(tally: Tally | None) -> str:
    """The live tally of a Run N or Run grid job: successes so far, the running rate with its 95%
    interval, and each trial's outcome (empty when no such job ran)."""
    if tally is None:
        return ""
    ended = f"; {tally.ended}" if tally.ended else ""
    if not tally.done:
        return f"0 of {tally.planned} trials done{ended}"
    rate, lo, hi = tally.rate_with_interval()
    marks = " ".join(f"{label} {'✓' if ok else '✗'}" for label, ok in tally.outcomes)
    return (
        f"**{tally.successes}/{tally.done}** succeeded ({tally.done} of {tally.planned} done{ended}): "
        f"{100 * rate:.1f}% (95% CI {100 * lo:.1f}–{100 * hi:.1f}%)\n\n{marks}"
    )


def calibration_markdown(progress: CalibrationProgress) -> str:
    """A registration's progress, then (once done) its residuals and the bench file written."""
    if not progress.lines:
        ended = f"; {progress.ended}" if progress.ended else ""
        return f"{progress.done} of {progress.planned} poses{ended}"
    return "\n\n".join(f"`{line}`" if ": pose " in line else line for line in progress.lines)


class RunTab:
    """The Run tab's controls; every button only enqueues a session action (with control)."""

    def __init__(self, gui: viser.GuiApi, session: HeadlessConsole, actions: Actions) -> None:
        self.session, self.actions = session, actions
        on = actions.on
        # The cameras' last windows (the circle and crops drawn), side by side at the top of the
        # tab, so a supervisor sees them without scrolling.
        self.camera_panels = {
            name: waiting_panel(f"{label}: no image read yet") for name, label in CAMERA_PANELS.items()
        }
        self.cameras_image = gui.add_image(
            side_by_side(list(self.camera_panels.values())), label=" | ".join(CAMERA_PANELS.values())
        )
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
        self.progress = gui.add_progress_bar(0.0, visible=False)
        self.tally_md = gui.add_markdown("")
        with gui.add_folder("Calibrate", expand_by_default=False):
            self.calibrate_arm = gui.add_dropdown("Arm", (*ARM_NAMES, "both"), initial_value=ARM_NAMES[0])
            self.calibrate_camera = gui.add_dropdown("Camera", CAMERA_NAMES, initial_value="stereo")
            self.calibrate_poses = gui.add_number(
                "Poses", CalibrationConfig.poses, min=MIN_POSES, max=60, step=1
            )
            calibrate = gui.add_button("Calibrate", hint=CALIBRATE_HINT)
            calibrate.on_click(
                on(
                    lambda: session.calibrate(
                        self.calibrate_arm.value, self.calibrate_camera.value, int(self.calibrate_poses.value)
                    )
                )
            )
            self.action_buttons.append(calibrate)
            self.calibration_progress = gui.add_progress_bar(0.0, visible=False)
            self.calibration_md = gui.add_markdown("")
        self.servo_plot = gui.add_uplot(
            (np.zeros(1), np.zeros(1), np.zeros(1)),
            (
                uplot.Series(label="iteration"),
                uplot.Series(label="update size", stroke="#3b82f6", width=2, scale="size"),
                uplot.Series(label="inliers", stroke="#22c55e", width=2, scale="inliers"),
            ),
            title="servo: update size (rad or m) and inliers per iteration",
            scales={
                "x": uplot.Scale(time=False, auto=True),
                "size": uplot.Scale(auto=True),
                "inliers": uplot.Scale(auto=True),
            },
            axes=(uplot.Axis(), uplot.Axis(scale="size"), uplot.Axis(scale="inliers", side=1)),
            aspect=2.0,
        )
        self._shown_servo = -1

    def show_cameras(self, panels: dict[str, np.ndarray]) -> None:
        """New panels (`PANEL_SIZE`) of some cameras, by name, shown beside the others' (the row
        is encoded and sent once)."""
        self.camera_panels.update(panels)
        self.cameras_image.image = side_by_side(list(self.camera_panels.values()))

    def show_progress(
        self, tally: Tally | None, servo: list[ServoSample], calibration: CalibrationProgress | None = None
    ) -> None:
        """The Run N / Run grid progress and tally, the servo plot and a registration's progress
        and residuals (called by the view)."""
        self.calibration_progress.visible = calibration is not None and not calibration.ended
        if calibration is not None:
            self.calibration_progress.value = 100.0 * calibration.done / calibration.planned  # type: ignore[misc]  # viser defines value's setter apart
            self.calibration_md.content = calibration_markdown(calibration)
        self.progress.visible = tally is not None and not tally.ended
        if tally is not None:
            self.progress.value = 100.0 * tally.done / tally.planned  # type: ignore[misc]  # viser defines value's setter apart
        self.tally_md.content = tally_markdown(tally)
        if len(servo) != self._shown_servo:
            self._shown_servo = len(servo)
            x = np.arange(max(1, len(servo)), dtype=float)
            size = np.array([s.update_size for s in servo] or [0.0])
            inliers = np.array([float(s.inliers) for s in servo] or [0.0])
            self.servo_plot.data = (x, size, inliers)

    def _on_method(self, event: viser.GuiEvent) -> None:
        """Switch the method (with control); a refused switch puts the picker back."""
        name = self.method.value
        if name != self.session.status().method and not self.actions.act(
            event.client_id, lambda: self.session.set_method(name)
        ):
            self.method.value = self.session.status().method  # type: ignore[misc]  # viser defines value's setter apart
