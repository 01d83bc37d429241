"""The console's Review tab: open a folder (of evaluation runs, or of .mcap recordings), pick a
run and a recorded trial (listed with its verdict), load it, move through it with the time
slider or play it; the view shows the recording until Back to live."""

from __future__ import annotations

from collections.abc import Callable

import viser

from houston.core.errors import HoustonError
from houston.server.console.actions import Actions
from houston.server.console.review import ReviewSession
from houston.server.console.scene import waiting_panel
from houston.server.recordings.reader import Moment

__all__ = ["ReviewTab"]


class ReviewTab:
    """The Review tab's controls and what the refresh loop reads: `reviewing` (the view shows the
    recording, not the live rig) and `advance` (one step of playback). `show` draws a moment's
    arms and cloud in the app's 3D scene."""

    def __init__(
        self, gui: viser.GuiApi, review: ReviewSession, actions: Actions, show: Callable[[Moment], None]
    ) -> None:
        self.review, self.actions, self._show = review, actions, show
        self.reviewing = False
        self.playing = False
        self._trial_keys: dict[str, str] = {}
        self.folder = gui.add_text("Folder", str(review.root))
        open_folder = gui.add_button("Open folder")
        open_folder.on_click(lambda e: self._guard(e.client_id, self._open_folder))
        self.run_choice = gui.add_dropdown("Run", tuple(review.runs()) or ("(none)",))
        refresh_runs = gui.add_button("Refresh runs")
        refresh_runs.on_click(lambda e: self._refresh_runs())
        self.trial_choice = gui.add_dropdown("Trial", ("(none)",))
        self.run_choice.on_update(lambda e: self._refresh_trials())
        load = gui.add_button("Load")
        load.on_click(lambda e: self._guard(e.client_id, self._load_trial))
        self.time_slider = gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0)
        self.time_slider.on_update(
            lambda e: self._guard(e.client_id, lambda: self.seek(self.time_slider.value))
        )
        play = gui.add_button("Play / pause")
        play.on_click(lambda e: self._toggle_play())
        self.review_md = gui.add_markdown("no trial loaded")
        self.review_images = {
            name: gui.add_image(waiting_panel(f"{name}: no trial loaded"), label=f"review {name}")
            for name in ("stereo_left", "overhead")
        }
        live = gui.add_button("Back to live")
        live.on_click(lambda e: self._back_to_live())
        self._refresh_trials()

    def _guard(self, client_id: int | None, action: Callable[[], object]) -> None:
        try:
            action()
        except HoustonError as exc:
            self.actions.tell(client_id, "Review", str(exc))

    def _open_folder(self) -> None:
        self.review.open(self.folder.value)
        self._refresh_runs()

    def _refresh_runs(self) -> None:
        self.folder.value = str(self.review.root)  # type: ignore[misc]  # viser defines value's setter apart
        self.run_choice.options = tuple(self.review.runs()) or ("(none)",)
        self._refresh_trials()

    def _refresh_trials(self) -> None:
        run = self.run_choice.value
        self._trial_keys = self.review.trial_choices(run) if run != "(none)" else {}
        self.trial_choice.options = tuple(self._trial_keys) or ("(none)",)

    def _load_trial(self) -> None:
        choice = self.trial_choice.value
        recording = self.review.load(self.run_choice.value, self._trial_keys.get(choice, choice))
        t0, t1 = recording.span_s
        self.time_slider.min, self.time_slider.max = t0, max(t1, t0 + 0.01)
        self.time_slider.value = t0  # type: ignore[misc]  # viser defines value's setter apart
        self.reviewing = True
        self.seek(t0)

    def seek(self, t_s: float) -> None:
        """Show the loaded recording at `t_s`: its images, verdict and phase, arms and cloud."""
        if self.review.recording is None:
            return
        moment = self.review.seek(t_s)
        self.reviewing = True
        for name, handle in self.review_images.items():
            if name in moment.images:
                handle.image = moment.images[name]
        phase = moment.event["phase"] if moment.event else "-"
        needle = moment.needle or {}
        self.review_md.content = (
            f"{self.review.verdict_text()}\n\nt = {moment.t_s:.2f} s · phase `{phase}` · "
            f"needle {'found' if needle.get('found') else 'not found'}, inliers {needle.get('inliers', 0)}"
        )
        self._show(moment)

    def advance(self, dt_s: float) -> None:
        """One view refresh while reviewing: playing moves the time on by `dt_s` (and stops at the end)."""
        if self.playing and self.review.recording is not None:
            t = self.review.t_s + dt_s
            if t >= self.review.recording.span_s[1]:
                self.playing = False
            self.time_slider.value = t  # type: ignore[misc]  # viser defines value's setter apart
            self.seek(t)

    def _toggle_play(self) -> None:
        self.playing = not self.playing and self.review.recording is not None

    def _back_to_live(self) -> None:
        self.reviewing = self.playing = False
