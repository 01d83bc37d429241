"""`houston console`: the operator console in the browser (viser).

The 3D view shows both PSMs from the URDF at their encoder poses, the needle cloud with RANSAC
inliers and outliers coloured, the fitted circle with its normal, the cameras and the workspace
box; panels show what the cameras last gave the controller and the status. Buttons only
enqueue actions on the session's control worker; the view refreshes on its own thread at
`update_hz` and never waits for the control loop. One browser holds control at a time
(take / release); the others watch. Stop works from every browser. There is no
authentication: the console listens on 127.0.0.1 unless told otherwise, and the Share button
is hidden and share requests refused. Brand (title, colour, logo), the Help tab's text and its
evaluation report page come from `web_assets/` (see `assets.py`).
"""

from __future__ import annotations

import functools
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import viser
from viser.extras import ViserUrdf

from houston.control.crops import AXES, CROPS, crop_roi, jaw_point
from houston.control.methods import METHOD_NAMES, METHODS
from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo, Roi
from houston.core.needle_state import NeedleState
from houston.core.transforms import inv_T
from houston.core.urdf import psm_urdf_path
from houston.server.console.assets import load_assets, report_page
from houston.server.console.review import ReviewSession
from houston.server.console.scene import (
    INLIER_RGB,
    OUTLIER_RGB,
    circle_points,
    circle_segments,
    cloud_colors,
    normal_segment,
    viser_pose,
)
from houston.server.console.session import ConsoleSession

log = logging.getLogger(__name__)
ACTIONS = {"Acquire": "acquire", "Present": "present", "Position": "position", "Grasp": "grasp"}
ARROWS = {"←": ("x", -1), "→": ("x", 1), "↑": ("y", 1), "↓": ("y", -1)}
HOTKEYS = {"arrowleft": "←", "arrowright": "→", "arrowup": "↑", "arrowdown": "↓"}


class ShareRefused(HoustonError):
    """The console never opens a public share link."""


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


METHOD_HINT = "; ".join(f"{m.name}: {m.description}" for m in METHODS.values())


def draw_circle(
    rgb: np.ndarray, points_world: np.ndarray, info: CameraInfo, T_world_camera: np.ndarray, roi: Roi
) -> np.ndarray:
    """The (H, W, 3) window image with the fitted circle, points (N, 3) in the world,
    reprojected into it (green polyline)."""
    out = np.ascontiguousarray(rgb).copy()
    if len(points_world) < 2:
        return out
    wi = info.window(roi)
    p = (inv_T(T_world_camera) @ np.column_stack([points_world, np.ones(len(points_world))]).T)[:3]
    if np.any(p[2] <= 0):
        return out
    uv = wi.project(p.T)
    cv2.polylines(out, [np.round(uv).astype(np.int32)], False, (40, 220, 60), 1, cv2.LINE_AA)
    return out


class ConsoleApp:
    """The viser server, its scene and GUI, bound to a console session."""

    def __init__(
        self,
        session: ConsoleSession,
        host: str = "127.0.0.1",
        port: int = 8080,
        update_hz: float = 10.0,
        review: ReviewSession | None = None,
    ):
        self.session = session
        self.review = review or ReviewSession(Path("runs"))
        self._reviewing = False
        self._playing = False
        self.lock = ControlLock()
        self.assets = load_assets()  # web_assets/: brand, logo, help (a bad brand file: ConfigError)
        self.server = viser.ViserServer(host=host, port=port, label=self.assets.title, verbose=False)
        self.server.gui.configure_theme(
            titlebar_content=self.assets.titlebar(),
            control_width="large",
            dark_mode=self.assets.dark_mode,
            show_logo=False,
            show_share_button=False,
            brand_color=self.assets.brand_rgb,
        )
        self.server.request_share_url = self._refuse_share  # type: ignore[method-assign]  # share links stay off
        self.host = host
        self._period_s = 1.0 / update_hz
        self._running = True
        self._shown_images: dict[str, int] = {}
        self._build_scene()
        self._build_gui()
        self.server.on_client_disconnect(lambda client: self.lock.release(client.client_id))
        self._thread = threading.Thread(target=self._loop, name="houston-console-view", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.server.get_port()}"

    def _refuse_share(self, verbose: bool = True) -> str | None:
        raise ShareRefused("the console does not open public share links")

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        scene, rig = self.server.scene, self.session.rig
        scene.set_up_direction("+z")
        view = self.server.initial_camera  # over the bench, from the stereo camera's side
        view.position, view.look_at, view.up = (0.05, -0.38, 0.32), (0.0, 0.0, 0.05), (0.0, 0.0, 1.0)
        view.near = 0.01
        world = rig.bench.world
        lo, hi = np.array(world.workspace_min_m), np.array(world.workspace_max_m)
        scene.add_box(
            "/workspace", (90, 140, 220), tuple(hi - lo), wireframe=True, position=tuple((lo + hi) / 2)
        )
        self.urdfs: dict[str, ViserUrdf] = {}
        self.frustums: dict[str, viser.CameraFrustumHandle] = {}
        for name, arm in rig.arms.items():
            wxyz, pos = viser_pose(arm.T_world_base)
            scene.add_frame(f"/{name}", wxyz=wxyz, position=pos, show_axes=False)
            self.urdfs[name] = ViserUrdf(self.server, psm_urdf_path(), root_node_name=f"/{name}")
        for name, camera in self.session.cameras.items():
            wxyz, pos = viser_pose(camera.T_world_camera)
            info = camera.info
            fov = 2 * np.arctan2(info.height / 2, info.P[1, 1])
            self.frustums[name] = scene.add_camera_frustum(
                f"/cameras/{name}",
                fov,
                info.width / info.height,
                scale=0.03,
                thickness=1.5,
                thickness_units="screen",
                wxyz=wxyz,
                position=pos,
            )
        self.target = scene.add_frame("/target", axes_length=0.01, axes_radius=0.0005, visible=False)
        self.cloud = scene.add_point_cloud(
            "/needle/cloud", np.zeros((1, 3), np.float32), (0, 0, 0), point_size=0.0006, precision="float32"
        )
        self.circle = scene.add_line_segments(
            "/needle/circle", np.zeros((1, 2, 3)), (250, 200, 40), thickness=2.0, thickness_units="screen"
        )
        self.normal = scene.add_line_segments(
            "/needle/normal", np.zeros((1, 2, 3)), (60, 120, 250), thickness=2.0, thickness_units="screen"
        )

    # ------------------------------------------------------------------ GUI
    def _build_gui(self) -> None:
        gui = self.server.gui
        self.status_md = gui.add_markdown("**idle**")
        self.control_button = gui.add_button("Take control")
        self.control_button.on_click(lambda e: self._toggle_control(e.client_id))
        self.stop_button = gui.add_button("Stop", color="red", icon=None)
        self.stop_button.on_click(lambda e: self.session.stop())
        tabs = gui.add_tab_group()
        run = tabs.add_tab("Run")
        with run:
            self.config_id = gui.add_number("Configuration", 0, min=0, max=27, step=1)
            self.needle_id = gui.add_dropdown("Needle", ("1", "2", "3", "4"), initial_value="1")
            self.seed = gui.add_number("Seed", 0, min=0, step=1)
            self.giver = gui.add_dropdown("Giver", tuple(self.session.rig.arms), initial_value="PSM1")
            self.method = gui.add_dropdown(
                "Method", METHOD_NAMES, initial_value=self.session.status().method, hint=METHOD_HINT
            )
            self.method.on_update(self._on_method)
            self.action_buttons = [gui.add_button("Reset")]
            self.action_buttons[0].on_click(
                self._on(
                    lambda: self.session.reset(
                        int(self.config_id.value),
                        int(self.needle_id.value),
                        int(self.seed.value),
                        self.giver.value,
                    )
                )
            )
            for label, phase in ACTIONS.items():
                button = gui.add_button(label)
                button.on_click(self._on(functools.partial(self.session.run_phase, phase)))
                self.action_buttons.append(button)
            full = gui.add_button("Full handover")
            full.on_click(self._on(lambda: self.session.handover(1)))
            self.count = gui.add_number("Handovers", 10, min=1, max=50, step=1)
            many = gui.add_button("Run N handovers")
            many.on_click(self._on(lambda: self.session.handover(int(self.count.value))))
            grid = gui.add_button("Run grid")
            grid.on_click(
                self._on(lambda: self.session.grid(int(self.needle_id.value), int(self.seed.value)))
            )
            self.action_buttons += [full, many, grid]
            self.image_left = gui.add_image(np.zeros((192, 256, 3), np.uint8), label="stereo left")
            self.image_overhead = gui.add_image(np.zeros((200, 70, 3), np.uint8), label="overhead")
        label_tab = tabs.add_tab("Label")
        with label_tab:
            self.label_md = gui.add_markdown("")
            self.arrows = gui.add_button_group("Move the receiver and label", tuple(ARROWS))
            self.arrows.on_click(self._on_arrow)
            undo = gui.add_button("Undo last label")
            undo.on_click(self._on(self.session.undo_label))
            refresh = gui.add_button("Show the receiver's crops")
            refresh.on_click(self._on(self.session.refresh_crops))
            self.crop_images = {
                axis: gui.add_image(np.zeros((20, 20, 3), np.uint8), label=f"crop {axis}") for axis in AXES
            }
            self.action_buttons += [undo, refresh]
        review = tabs.add_tab("Review")
        with review:
            runs = self.review.runs()
            self.run_choice = gui.add_dropdown("Run", tuple(runs) or ("(none)",))
            refresh_runs = gui.add_button("Refresh runs")
            refresh_runs.on_click(lambda e: self._refresh_runs())
            self.trial_choice = gui.add_dropdown("Trial", ("(none)",))
            self.run_choice.on_update(lambda e: self._refresh_trials())
            load = gui.add_button("Load")
            load.on_click(lambda e: self._guard(e.client_id, self._load_trial))
            self.time_slider = gui.add_slider("Time (s)", 0.0, 1.0, 0.01, 0.0)
            self.time_slider.on_update(
                lambda e: self._guard(e.client_id, lambda: self._seek(self.time_slider.value))
            )
            play = gui.add_button("Play / pause")
            play.on_click(lambda e: self._toggle_play())
            self.review_md = gui.add_markdown("no trial loaded")
            self.review_images = {
                name: gui.add_image(np.zeros((20, 20, 3), np.uint8), label=f"review {name}")
                for name in ("stereo_left", "overhead")
            }
            live = gui.add_button("Back to live")
            live.on_click(lambda e: self._back_to_live())
            self._refresh_trials()
        with tabs.add_tab("Help"):
            self.help_md = gui.add_markdown(self.assets.help_md)
            with gui.add_folder("Evaluation report", expand_by_default=False):
                # report_page inlines every image; an image_root only keeps viser from warning
                self.report_md = gui.add_markdown(report_page(self.review.root), image_root=self.review.root)
                reload = gui.add_button("Reload report")
                reload.on_click(lambda e: self._reload_report())
        for key, arrow in HOTKEYS.items():
            command = gui.add_command(f"label {arrow}", hotkey=key)  # type: ignore[arg-type]  # viser types hotkeys narrower than it accepts
            command.on_trigger(functools.partial(self._on_hotkey, arrow))

    def _on_hotkey(self, arrow: str, event: viser.GuiEvent) -> None:
        self._arrow(event.client_id, event.client, arrow)

    def _reload_report(self) -> None:
        self.report_md.content = report_page(self.review.root)

    # ------------------------------------------------------------------ review
    def _on_method(self, event: viser.GuiEvent) -> None:
        name = self.method.value
        if name != self.session.status().method and not self._act(
            event.client_id, lambda: self.session.set_method(name)
        ):
            self.method.value = self.session.status().method  # type: ignore[misc]  # viser defines value's setter apart

    def _guard(self, client_id: int | None, action: Callable[[], object]) -> None:
        try:
            action()
        except HoustonError as exc:
            self._tell(client_id, "Review", str(exc))

    def _refresh_runs(self) -> None:
        self.run_choice.options = tuple(self.review.runs()) or ("(none)",)
        self._refresh_trials()

    def _refresh_trials(self) -> None:
        run = self.run_choice.value
        trials = self.review.trials(run) if run != "(none)" else []
        self.trial_choice.options = tuple(t["key"] for t in trials) or ("(none)",)

    def _load_trial(self) -> None:
        recording = self.review.load(self.run_choice.value, self.trial_choice.value)
        t0, t1 = recording.span_s
        self.time_slider.min, self.time_slider.max = t0, max(t1, t0 + 0.01)
        self.time_slider.value = t0  # type: ignore[misc]  # viser defines value's setter apart
        self._reviewing = True
        self._seek(t0)

    def _seek(self, t_s: float) -> None:
        if self.review.recording is None:
            return
        moment = self.review.seek(t_s)
        self._reviewing = True
        for name, handle in self.review_images.items():
            if name in moment.images:
                handle.image = moment.images[name]
        phase = moment.event["phase"] if moment.event else "-"
        needle = moment.needle or {}
        self.review_md.content = (
            f"{self.review.verdict_text()}\n\nt = {moment.t_s:.2f} s · phase `{phase}` · "
            f"needle {'found' if needle.get('found') else 'not found'}, inliers {needle.get('inliers', 0)}"
        )
        for name, q in moment.joints.items():
            if name in self.urdfs:
                jaw = moment.jaws.get(name, 0.0)
                self.urdfs[name].update_cfg(np.concatenate([q, [jaw / 2, -jaw / 2]]))
        if moment.cloud is not None and len(moment.cloud[0]):
            points, inlier = moment.cloud
            self.cloud.points = points.astype(np.float32)
            self.cloud.colors = np.where(inlier[:, None], INLIER_RGB, OUTLIER_RGB).astype(np.uint8)

    def _toggle_play(self) -> None:
        self._playing = not self._playing and self.review.recording is not None

    def _back_to_live(self) -> None:
        self._reviewing = self._playing = False

    def _toggle_control(self, client_id: int | None) -> None:
        if client_id is None:
            return
        if self.lock.holder == client_id:
            self.lock.release(client_id)
        elif not self.lock.take(client_id):
            self._tell(client_id, "Read-only", f"browser {self.lock.holder} holds control")

    def _tell(self, client_id: int | None, title: str, body: str) -> None:
        client = self.server.get_clients().get(client_id) if client_id is not None else None
        if client is not None:
            client.add_notification(title, body, auto_close_seconds=5.0, color="red")

    def _on(self, action: Callable[[], object]) -> Callable[[viser.GuiEvent], None]:
        def callback(event: viser.GuiEvent) -> None:
            self._act(event.client_id, action)

        return callback

    def _act(self, client_id: int | None, action: Callable[[], object]) -> bool:
        if not self.lock.allows(client_id):
            self._tell(client_id, "Read-only", "take control first")
            return False
        try:
            action()
        except HoustonError as exc:
            self._tell(client_id, "Not now", str(exc))
            return False
        return True

    def _on_arrow(self, event: viser.GuiEvent) -> None:
        self._arrow(event.client_id, event.client, self.arrows.value)

    def _arrow(self, client_id: int | None, client: object, arrow: str) -> None:
        axis, direction = ARROWS[arrow]
        self._act(client_id, lambda: self.session.label(axis, direction))

    # ------------------------------------------------------------------ refresh
    def _loop(self) -> None:
        while self._running:
            try:
                self.refresh()
            except Exception:  # the view must keep going whatever one frame did
                log.exception("console view update failed")
            threading.Event().wait(self._period_s)

    def refresh(self) -> None:
        """Push the current state to every browser (called at update_hz)."""
        if self._reviewing:
            if self._playing and self.review.recording is not None:
                t = self.review.t_s + self._period_s
                if t >= self.review.recording.span_s[1]:
                    self._playing = False
                self.time_slider.value = t  # type: ignore[misc]  # viser defines value's setter apart
                self._seek(t)
            self._status_text()
            return
        session = self.session
        for name, arm in session.rig.arms.items():
            try:
                q, jaw = arm.measured_jp(), arm.jaw_measured()
            except HoustonError:
                continue
            self.urdfs[name].update_cfg(np.concatenate([q, [jaw / 2, -jaw / 2]]))
        state = session.seen.needle
        radius = session.controller.observer.radius_m
        if state is not None:
            points, colors = cloud_colors(state)
            if len(points):
                self.cloud.points, self.cloud.colors = points, colors
            ring = circle_points(state, radius)
            self.circle.points = circle_segments(ring) if len(ring) else np.zeros((1, 2, 3), np.float32)
            normal = normal_segment(state)
            self.normal.points = normal if len(normal) else np.zeros((1, 2, 3), np.float32)
        self._images(state, radius)
        target = session.seen.target
        if target is not None:
            self.target.wxyz, self.target.position = viser_pose(target)
            self.target.visible = True
        self._status_text()

    def _status_text(self) -> None:
        session, status = self.session, self.session.status()
        busy = status.job is not None
        for button in self.action_buttons:
            button.disabled = busy
        holder = "nobody" if self.lock.holder is None else f"browser {self.lock.holder}"
        self.status_md.content = (
            f"**{status.job or 'idle'}** · phase `{status.phase}` {status.arm} · "
            f"iteration {status.iteration} · update {status.update_size:.4f} · inliers {status.inliers}\n\n"
            f"giver {status.giver} · handovers {status.handovers} · "
            f"configuration {'-' if status.config_id is None else status.config_id} · "
            f"needle {status.needle_id}\n\nlast failure: {status.last_failure or '-'}\n\n{status.message}\n\n"
            f"control: {holder}"
        )
        counts = session.label_counts()
        self.label_md.content = "labels: " + ", ".join(
            f"{a} {x}: {n}" for (a, x), n in sorted(counts.items())
        )
        self.label_md.content += f"\n\nreceiver: {session.receiver} (arrow keys or the buttons)"

    def _images(self, state: NeedleState | None, radius: float) -> None:
        seen = self.session.seen.images
        ring = circle_points(state, radius) if state is not None else np.zeros((0, 3))
        for name, handle in (("stereo_left", self.image_left), ("overhead", self.image_overhead)):
            image = seen.get(name)
            if image is None or self._shown_images.get(name) == id(image):
                continue
            self._shown_images[name] = id(image)
            camera = self.session.cameras[name]
            shown = draw_circle(image.rgb, ring, camera.info, camera.T_world_camera, image.roi)
            handle.image = self._draw_crop(shown, name, image.roi)
            self.frustums[name].image = image.rgb
            for axis, crop_handle in self.crop_images.items():
                if (image.roi.width, image.roi.height) == (CROPS[axis].width, CROPS[axis].height):
                    crop_handle.image = image.rgb

    def _draw_crop(self, rgb: np.ndarray, camera_name: str, window: Roi) -> np.ndarray:
        """Outline, on a camera window, the grasp-policy crop of the receiver that uses it."""
        session = self.session
        try:
            arm = session.rig.arms[session.receiver]
            for spec in CROPS.values():
                if spec.camera == camera_name:
                    roi = crop_roi(session.cameras[camera_name], jaw_point(arm), spec)
                    u, v = roi.u0 - window.u0, roi.v0 - window.v0
                    cv2.rectangle(rgb, (u, v), (u + roi.width - 1, v + roi.height - 1), (250, 160, 30), 1)
        except HoustonError:
            pass
        return rgb

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        self.server.stop()
