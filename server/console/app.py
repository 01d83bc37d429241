"""`houston console`: the operator console in the browser (viser).

The 3D view shows both PSMs from the URDF at their encoder poses, the needle cloud with RANSAC
inliers and outliers coloured, the fitted circle with its normal, the cameras and the workspace
box; panels show what the cameras last gave the controller and the status. Buttons only
enqueue actions on the session's control worker; the view refreshes on its own thread at
`update_hz` and never waits for the control loop. One browser holds control at a time
(take / release); the others watch. Stop works from every operator's browser. On 127.0.0.1 there
is no sign-in; anywhere else (or given credentials) a sign-in gate stands in front of viser
(`gate.py`): operators act, viewers only watch. The Share button is hidden and share requests
refused. A websocket message no viser client sends is ignored with one short line on stderr, no
traceback (`ws_guard.py`). Brand (title, colour, logo), the Help tab's text and its evaluation
report page come from `web_assets/` (see `assets.py`).

This module holds the server, theme, scene and refresh loop, and composes the tabs, one module
each: `tab_run.py`, `tab_label.py`, `tab_review.py`, `tab_masks.py` (with `--pairs`),
`tab_help.py`; they act through the `Actions` (`actions.py`) the app gives them. Who may act:
`control_lock.py`; what is drawn over the camera windows: `window_drawing.py`.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import viser

from houston.control.crops import CROPS
from houston.core.errors import HoustonError
from houston.core.needle_state import NeedleState
from houston.server.console.access import Access
from houston.server.console.actions import Actions
from houston.server.console.assets import load_assets
from houston.server.console.control_lock import TAKE_CONTROL, ControlLock, ShareRefused, control_label
from houston.server.console.headless import HeadlessConsole
from houston.server.console.review import ReviewSession
from houston.server.console.scene import (
    CIRCLE_RGB,
    CLOUD_POINT_SIZE_M,
    DRAPE_RGB,
    FITTED_NEEDLE_RGB,
    FRUSTUM_RGB,
    FRUSTUM_SCALE_M,
    INLIER_RGB,
    OUTLIER_RGB,
    TABLE_THICKNESS_M,
    TRUE_NEEDLE_RGB,
    TUBE_RADIUS_M,
    circle_points,
    circle_segments,
    cloud_colors,
    follow_view,
    initial_view,
    label_crop,
    needle_pose,
    normal_segment,
    panel_image,
    viser_pose,
)
from houston.server.console.tab_help import HelpTab
from houston.server.console.tab_label import LabelTab
from houston.server.console.tab_masks import MasksTab
from houston.server.console.tab_review import ReviewTab
from houston.server.console.tab_run import RunTab
from houston.server.console.tool_geometry import needle_tube, part_poses, tool_parts
from houston.server.console.viser_server import notify, run_telling, serve_page
from houston.server.console.window_drawing import draw_circle, draw_crop
from houston.server.console.ws_guard import install_ws_guard
from houston.server.datasets.mask_labels import MaskLabelSession
from houston.server.recordings.reader import Moment
from houston.sim.needle import needle_by_id

__all__ = ["ARM_REDRAW_TOLERANCE", "FOLLOW_TOLERANCE_M", "STOP_HOTKEY", "ConsoleApp"]

log = logging.getLogger(__name__)


STOP_HOTKEY = "escape"  # as the Stop button: any operator's browser, with or without control
# The view redraws an arm when a joint or its jaw moved more than this (rad or m), and moves a
# follow view when the needle moved more than FOLLOW_TOLERANCE_M (m): still arms cost no traffic.
ARM_REDRAW_TOLERANCE = 1e-5
FOLLOW_TOLERANCE_M = 5e-4


class ConsoleApp:
    """The viser server, its scene and GUI, bound to a console session."""

    def __init__(
        self,
        session: HeadlessConsole,
        host: str = "127.0.0.1",
        port: int = 8080,
        update_hz: float = 12.0,
        review: ReviewSession | None = None,
        masks: MaskLabelSession | None = None,
        access: Access | None = None,
    ):
        self.session = session
        self.masks = masks
        self.lock = ControlLock()
        self.assets = load_assets()  # web_assets/: brand, logo, help (a bad brand file: ConfigError)
        self.ws_guard = install_ws_guard()  # messages no viser client sends: one line, no traceback
        # Off loopback (or given credentials) a sign-in gate on host:port, viser behind it.
        self.server, self.gate = serve_page(self.assets, host, port, self.assets.title, access)
        self.server.request_share_url = self._refuse_share  # type: ignore[method-assign]  # share links stay off
        self.host = host
        self._period_s = 1.0 / update_hz
        self._running = True
        self.refreshes = 0  # view updates pushed so far (for `houston bench console`)
        self._shown_images: dict[str, int] = {}
        self._shown_arms: dict[str, np.ndarray] = {}
        self._shown_state: NeedleState | None = None
        self._build_scene()
        self._build_gui(review or ReviewSession(Path("runs")))
        self.server.on_client_disconnect(self._on_disconnect)
        self._thread = threading.Thread(target=self._loop, name="houston-console-view", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        """The console's address (the gate's, where browsers sign in)."""
        return self.gate.url if self.gate is not None else f"http://{self.host}:{self.server.get_port()}"

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        self.lock.release(client.client_id)
        self.control_button.label = control_label(self.lock.holder)

    def _refuse_share(self, verbose: bool = True) -> str | None:
        raise ShareRefused("the console does not open public share links")

    # ------------------------------------------------------------------ scene
    def _build_scene(self) -> None:
        scene, rig = self.server.scene, self.session.rig
        scene.set_up_direction("+z")
        # Lab PCs draw WebGL in software: the environment map and shadow maps took Chromium from
        # 19 to 5 frames a second here, and a click then waited for the frames (docs: issue 30).
        scene.configure_environment_map(None)
        scene.configure_default_lights(True, cast_shadow=False)
        world = rig.bench.world
        lo, hi = np.array(world.workspace_min_m), np.array(world.workspace_max_m)
        view = self.server.initial_camera
        view.position, view.look_at, view.up = initial_view(
            rig.bench.stereo.T_world_camera, np.array(world.workspace_center_m)
        )
        view.near = 0.005
        sx, sy = world.table_size_m
        scene.add_box(
            "/table", DRAPE_RGB, (sx, sy, TABLE_THICKNESS_M), position=(0.0, 0.0, -TABLE_THICKNESS_M / 2)
        )
        scene.add_box(
            "/workspace", (90, 140, 220), tuple(hi - lo), wireframe=True, position=tuple((lo + hi) / 2)
        )
        self.tools: dict[str, dict[str, viser.MeshHandle]] = {}
        for name, arm in rig.arms.items():
            wxyz, pos = viser_pose(arm.T_world_base)
            scene.add_frame(f"/{name}", wxyz=wxyz, position=pos, show_axes=False)
            scene.add_label(f"/{name}/label", name, position=(0.0, 0.0, 0.02))
            self.tools[name] = {
                part.name: scene.add_mesh_simple(
                    f"/{name}/{part.name}",
                    part.mesh.vertices,
                    part.mesh.faces,
                    color=part.rgb,
                    flat_shading=False,
                )
                for part in tool_parts()
            }
        self.frustums: dict[str, viser.CameraFrustumHandle] = {}
        for name, camera in self.session.cameras.items():
            wxyz, pos = viser_pose(camera.T_world_camera)
            info = camera.info
            fov = 2 * np.arctan2(info.height / 2, info.P[1, 1])
            self.frustums[name] = scene.add_camera_frustum(
                f"/cameras/{name}",
                fov,
                info.width / info.height,
                scale=FRUSTUM_SCALE_M,
                color=FRUSTUM_RGB,
                thickness=1.0,
                thickness_units="screen",
                wxyz=wxyz,
                position=pos,
                visible=False,
            )
        self.target = scene.add_frame("/target", axes_length=0.01, axes_radius=0.0005, visible=False)
        self.cloud = scene.add_point_cloud(
            "/needle/cloud",
            np.zeros((1, 3), np.float32),
            (0, 0, 0),
            point_size=CLOUD_POINT_SIZE_M,
            point_shape="circle",
            precision="float32",
        )
        self.circle = scene.add_line_segments(
            "/needle/circle", np.zeros((1, 2, 3)), CIRCLE_RGB, thickness=2.0, thickness_units="screen"
        )
        self.normal = scene.add_line_segments(
            "/needle/normal", np.zeros((1, 2, 3)), (60, 120, 250), thickness=3.0, thickness_units="screen"
        )
        self._needle_tubes: dict[str, tuple[int, viser.MeshHandle]] = {}

    def _needle_tube(self, which: str, needle_id: int, rgb: tuple[int, int, int]) -> viser.MeshHandle:
        """The tube of needle `needle_id` in its own frame (made again when the needle changes)."""
        made = self._needle_tubes.get(which)
        if made is not None and made[0] == needle_id:
            return made[1]
        if made is not None:
            made[1].remove()
        spec = needle_by_id(needle_id)
        mesh = needle_tube(
            np.zeros(3),
            np.array([0.0, 0.0, 1.0]),
            spec.radius_m,
            TUBE_RADIUS_M,
            np.array([1.0, 0.0, 0.0]),
            spec.arc_rad,
        )
        handle = self.server.scene.add_mesh_simple(f"/needle/{which}", mesh.vertices, mesh.faces, color=rgb)
        self._needle_tubes[which] = (needle_id, handle)
        return handle

    def _show_arm(self, name: str, q: np.ndarray, jaw_rad: float) -> None:
        for part, T in part_poses(q, jaw_rad).items():
            handle = self.tools[name][part]
            handle.wxyz, handle.position = viser_pose(T)

    def _show_moment(self, moment: Moment) -> None:
        """A recorded moment in the 3D view: the arms at their joints and jaws, the needle cloud."""
        for name, q in moment.joints.items():
            if name in self.tools:
                self._show_arm(name, q, moment.jaws.get(name, 0.0))
        if moment.cloud is not None and len(moment.cloud[0]):
            points, inlier = moment.cloud
            self.cloud.points = points.astype(np.float32)
            self.cloud.colors = np.where(inlier[:, None], INLIER_RGB, OUTLIER_RGB).astype(np.uint8)

    # ------------------------------------------------------------------ GUI
    def _build_gui(self, review: ReviewSession) -> None:
        gui = self.server.gui
        self.status_md = gui.add_markdown("**idle**")
        self.control_button = gui.add_button(TAKE_CONTROL)
        self.control_button.on_click(lambda e: self._toggle_control(e.client_id))
        self.stop_button = gui.add_button("Stop", color="red", icon=None)
        self.stop_button.on_click(lambda e: self.session.stop())
        stop_key = gui.add_command("stop the arms", hotkey=STOP_HOTKEY)  # type: ignore[arg-type]  # viser types hotkeys narrower than it accepts
        stop_key.on_trigger(lambda e: self.session.stop())
        with gui.add_folder("View", expand_by_default=False):
            self.follow = gui.add_checkbox("Follow the needle", False, hint="keep the fitted needle centred")
            self.show_frustums = gui.add_checkbox(
                "Show the cameras", False, hint="the cameras' frustums, where the bench file puts them"
            )
            self.show_frustums.on_update(lambda _: self._show_frustums(self.show_frustums.value))
            self.show_truth = gui.add_checkbox(
                "Show the true needle",
                False,
                disabled=self.session.rig.sim is None,
                hint="simulator only: the needle where it really is (red), beside the fitted one (gold)",
            )
        actions = Actions(act=self._act, tell=self._tell)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run"):
            self.run_tab = RunTab(gui, self.session, actions)
        with tabs.add_tab("Label"):
            self.label_tab = LabelTab(gui, self.session, actions)
        with tabs.add_tab("Review"):
            self.review_tab = ReviewTab(gui, review, actions, self._show_moment)
        self.masks_tab = None
        if self.masks is not None:
            with tabs.add_tab("Masks"):
                masks = self.masks
                self.masks_tab = MasksTab(
                    gui, masks, actions, lambda then: self.session.snapshot(masks.pairs_root, then)
                )
        with tabs.add_tab("Help"):
            self.help_tab = HelpTab(gui, self.assets.help_md, lambda: self.review.root)
        self.label_tab.bind_hotkeys(gui)
        self.action_buttons = self.run_tab.action_buttons + self.label_tab.action_buttons  # off while busy

    def _show_frustums(self, visible: bool) -> None:
        for frustum in self.frustums.values():
            frustum.visible = visible

    @property
    def review(self) -> ReviewSession:
        """The Review tab's session (runs under its root; the Help tab's report comes from there)."""
        return self.review_tab.review

    @review.setter
    def review(self, review: ReviewSession) -> None:
        self.review_tab.review = review

    # ------------------------------------------------------------------ control
    def _toggle_control(self, client_id: int | None) -> None:
        if client_id is None:
            return
        if self.lock.holder == client_id:
            self.lock.release(client_id)
        elif not self.lock.take(client_id):
            self._tell(client_id, "Read-only", f"browser {self.lock.holder} holds control")
        self.control_button.label = control_label(self.lock.holder)

    def _tell(self, client_id: int | None, title: str, body: str) -> None:
        notify(self.server, client_id, title, body)

    def _act(self, client_id: int | None, action: Callable[[], object]) -> bool:
        if not self.lock.allows(client_id):
            self._tell(client_id, "Read-only", "take control first")
            return False
        return run_telling(action, lambda title, body: self._tell(client_id, title, body))

    # ------------------------------------------------------------------ refresh
    def _loop(self) -> None:
        wake = threading.Event()
        due = time.monotonic()
        while self._running:
            try:
                self.refresh()
            except Exception:  # the view must keep going whatever one frame did
                log.exception("console view update failed")
            self.refreshes += 1
            due = max(due + self._period_s, time.monotonic() - self._period_s)
            wake.wait(max(0.0, due - time.monotonic()))

    def refresh(self) -> None:
        """Push the current state to every browser (called at update_hz)."""
        if self.review_tab.reviewing:
            self.review_tab.advance(self._period_s)
            self._status_text()
            return
        session = self.session
        for name, arm in session.rig.arms.items():
            try:
                q, jaw = arm.measured_jp(), arm.jaw_measured()
            except HoustonError:
                continue
            pose = np.concatenate([q, [jaw]])
            shown = self._shown_arms.get(name)
            if shown is None or np.max(np.abs(shown - pose)) > ARM_REDRAW_TOLERANCE:
                self._shown_arms[name] = pose
                self._show_arm(name, q, jaw)
        state = session.seen.needle
        radius = session.controller.observer.radius_m
        needle_id = session.status().needle_id
        if state is not None and state is not self._shown_state:
            self._shown_state = state
            self._show_needle(state, radius, needle_id)
        if state is not None and self.follow.value:
            self._follow(state)
        self._true_needle(needle_id)
        self._images(state, radius)
        target = session.seen.target
        if target is not None:
            self.target.wxyz, self.target.position = viser_pose(target)
            self.target.visible = True
        status = session.status()
        self.run_tab.show_progress(status.tally, list(session.seen.servo), status.calibration)
        self._status_text()

    def _show_needle(self, state: NeedleState, radius: float, needle_id: int) -> None:
        """A new estimate: its cloud, circle, normal and the needle tube at the fitted pose."""
        points, colors = cloud_colors(state)
        if len(points):
            self.cloud.points, self.cloud.colors = points, colors
        ring = circle_points(state, radius)
        self.circle.points = circle_segments(ring) if len(ring) else np.zeros((1, 2, 3), np.float32)
        normal = normal_segment(state)
        self.normal.points = normal if len(normal) else np.zeros((1, 2, 3), np.float32)
        T_needle = needle_pose(state)
        tube = self._needle_tube("fitted", needle_id, FITTED_NEEDLE_RGB)
        tube.visible = T_needle is not None
        if T_needle is not None:
            tube.wxyz, tube.position = viser_pose(T_needle)

    def _follow(self, state: NeedleState) -> None:
        """Keep the fitted needle centred in every browser's view (moved only when it moves)."""
        T_needle = needle_pose(state)
        if T_needle is None:
            return
        for client in self.server.get_clients().values():
            camera = client.camera
            look_at = np.asarray(camera.look_at)
            if np.linalg.norm(look_at - T_needle[:3, 3]) > FOLLOW_TOLERANCE_M:
                camera.position, camera.look_at = follow_view(
                    np.asarray(camera.position), look_at, T_needle[:3, 3]
                )

    def _true_needle(self, needle_id: int) -> None:
        """The needle where the simulator has it, while the toggle is on (a scorer's view)."""
        sim = self.session.rig.sim
        shown = sim is not None and bool(self.show_truth.value)
        if not shown and "true" not in self._needle_tubes:
            return
        tube = self._needle_tube("true", needle_id, TRUE_NEEDLE_RGB)
        if tube.visible != shown:
            tube.visible = shown
        if shown and sim is not None:
            try:
                T = sim.ground_truth().T_world_needle
            except HoustonError:
                tube.visible = False
                return
            if np.linalg.norm(
                np.asarray(tube.position) - T[:3, 3]
            ) > FOLLOW_TOLERANCE_M / 5 or not np.allclose(tube.wxyz, viser_pose(T)[0], atol=1e-3):
                tube.wxyz, tube.position = viser_pose(T)

    def _status_text(self) -> None:
        session, status = self.session, self.session.status()
        busy = status.job is not None
        for button in self.action_buttons:
            button.disabled = busy
        holder = "nobody" if self.lock.holder is None else f"browser {self.lock.holder}"
        arms = " · ".join(f"{name} {arm.operating_state().value}" for name, arm in session.rig.arms.items())
        self.control_button.label = control_label(self.lock.holder)
        self.status_md.content = (
            f"**{status.job or 'idle'}** · phase `{status.phase}` {status.arm} · "
            f"iteration {status.iteration} · update {status.update_size:.4f} · inliers {status.inliers}\n\n"
            f"giver {status.giver} · handovers {status.handovers} · "
            f"configuration {'-' if status.config_id is None else status.config_id} · "
            f"needle {status.needle_id}\n\nlast failure: {status.last_failure or '-'}\n\n"
            f"last job: {status.last_job or '-'}\n\n{status.message}\n\n"
            f"control: {holder}\n\narms: {arms}"
        )
        counts = session.label_counts()
        label_md = self.label_tab.label_md
        label_md.content = "labels: " + ", ".join(f"{a} {x}: {n}" for (a, x), n in sorted(counts.items()))
        label_md.content += f"\n\nreceiver: {session.receiver} (arrow keys or the buttons)"
        self.label_tab.show_training(status.training, status.grasp_weights)

    def _images(self, state: NeedleState | None, radius: float) -> None:
        seen = self.session.seen.images
        ring = circle_points(state, radius) if state is not None else np.zeros((0, 3))
        panels = {}
        for name in self.run_tab.camera_panels:
            image = seen.get(name)
            if image is None or self._shown_images.get(name) == id(image):
                continue
            self._shown_images[name] = id(image)
            camera = self.session.cameras[name]
            shown = draw_circle(image.rgb, ring, camera.info, camera.T_world_camera, image.roi)
            panels[name] = panel_image(draw_crop(shown, self.session, name, image.roi))
            for axis, crop_handle in self.label_tab.crop_images.items():
                if (image.roi.width, image.roi.height) == (CROPS[axis].width, CROPS[axis].height):
                    receiver = self.session.rig.arms[self.session.receiver]
                    crop_handle.image = label_crop(
                        image.rgb, image.roi, camera.info, camera.T_world_camera, receiver.measured_cp()
                    )
        if panels:
            self.run_tab.show_cameras(panels)

    def close(self) -> None:
        self._running = False
        self._thread.join(timeout=2.0)
        if self.gate is not None:
            self.gate.close()
        self.server.stop()
        self.ws_guard.report()
