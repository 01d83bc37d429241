"""The Masks tab: label the needle's mask on a lab's stereo snapshots (`MaskLabelSession`). On the
labelling page (`houston label masks`) the pair fills the canvas, side by side and enlarged: click
points on the wire in either window and the circle of known radius is fitted in 3D and drawn in
both; drag a click to move it; paint or erase (the brush) what the circle cannot draw; accept,
reject, undo. In the console (no canvas of its own: the 3D view is the robot's) the windows show
in the panel and a click is given by its pixel. Every control only calls the session through
`Actions`; what a click or drag means is `mask_canvas.apply_gesture`."""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
import viser

from houston.perception.arc_label import IMAGES
from houston.server.console.actions import Actions
from houston.server.console.mask_canvas import (
    CLICK_MODES,
    DISPLAY_SCALE,
    FIT_MODE,
    CanvasLayout,
    apply_gesture,
    arc_pixels,
    canvas_picture,
    click_pixels,
    point_on_canvas,
)
from houston.server.datasets.mask_labels import MaskLabelSession

__all__ = ["SHOWN_SCALE", "MasksTab", "overlay"]

SHOWN_SCALE = 2  # in the console's panel the windows are shown this many times larger
MASK_RGB = (255, 40, 40)


def overlay(rgb: np.ndarray, mask: np.ndarray, scale: int = SHOWN_SCALE) -> np.ndarray:
    """(H·scale, W·scale, 3) uint8: the image with the mask's pixels in MASK_RGB, enlarged."""
    out = rgb.copy()
    out[mask] = MASK_RGB
    return np.repeat(np.repeat(out, scale, axis=0), scale, axis=1)


def _blank() -> np.ndarray:
    return np.full((96, 128, 3), 128, np.uint8)


class _Canvas:
    """The pair on the scene: one image node per window, their clicks and drags turned into
    gestures for `run(image, path_px)`."""

    def __init__(self, scene: viser.SceneApi, run: Callable[[int, str, list[tuple[float, float]]], None]):
        self.scene, self.run = scene, run
        self.layout: CanvasLayout | None = None
        self.nodes: dict[str, viser.ImageHandle] = {}
        self.paths: dict[tuple[int, str], list[tuple[float, float]]] = {}
        self.lock = threading.Lock()

    def show(self, pictures: dict[str, np.ndarray], width_px: int, height_px: int) -> None:
        layout = CanvasLayout(width_px, height_px)
        if layout != self.layout:
            for node in self.nodes.values():
                node.remove()
            self.layout, self.nodes = layout, {}
            for name in IMAGES:
                node = self.scene.add_image(
                    f"/masks/{name}",
                    pictures[name],
                    *layout.size,
                    format="jpeg",
                    jpeg_quality=92,
                    position=layout.centre(name),
                    cast_shadow=False,
                )
                node.on_click(self._clicked(name))
                node.on_drag("left")(self._dragged(name))
                self.nodes[name] = node
            return
        for name, node in self.nodes.items():
            node.image = pictures[name]

    def frame(self, camera: viser.CameraHandle) -> None:
        """Point a browser's camera so the pair spans its canvas's width."""
        if self.layout is None or camera.image_height <= 0:
            return
        position, look_at, up = self.layout.camera(camera.image_width / camera.image_height, camera.fov)
        with camera.client.atomic():
            camera.up_direction = up
            camera.position = position
            camera.look_at = look_at

    def _clicked(self, name: str) -> Callable[[viser.SceneNodePointerEvent], None]:
        def callback(event: viser.SceneNodePointerEvent) -> None:
            self._on_click(name, event)

        return callback

    def _dragged(self, name: str) -> Callable[[viser.SceneNodeDragEvent], None]:
        def callback(event: viser.SceneNodeDragEvent) -> None:
            self._on_drag(name, event)

        return callback

    def _pixel(self, name: str, point: np.ndarray | None) -> tuple[float, float] | None:
        if point is None or self.layout is None:
            return None
        return self.layout.pixel(name, point)

    def _on_click(self, name: str, event: viser.SceneNodePointerEvent) -> None:
        origin = np.asarray(event.ray_origin)
        pixel = self._pixel(name, point_on_canvas(origin, origin + np.asarray(event.ray_direction)))
        if pixel is not None:
            self.run(event.client_id, name, [pixel])

    def _on_drag(self, name: str, event: viser.SceneNodeDragEvent) -> None:
        eye = np.asarray(event.client.camera.position)
        pixel = self._pixel(name, point_on_canvas(eye, np.asarray(event.end_position)))
        key = (event.client_id, name)
        with self.lock:
            if event.phase == "start":
                start = self._pixel(name, point_on_canvas(eye, np.asarray(event.start_position)))
                self.paths[key] = [start] if start is not None else []
            if pixel is not None and key in self.paths:
                self.paths[key].append(pixel)
            path = self.paths.pop(key, []) if event.phase == "end" else None
        if path:
            self.run(event.client_id, name, path)


class MasksTab:
    """The Masks tab's controls and images, bound to one labelling session."""

    def __init__(
        self,
        gui: viser.GuiApi,
        session: MaskLabelSession,
        actions: Actions,
        snapshot: Callable[[Callable[[object], None]], None] | None = None,
        scene: viser.SceneApi | None = None,
    ) -> None:
        """`snapshot(then)`, where the page is the console's: save the cameras' pair among the
        snapshots, then call `then` (the tab lists them again). `scene`, on the labelling page:
        the pair is drawn there, large, and clicked there."""
        self.session, self.actions = session, actions
        self.status_md = gui.add_markdown("")
        if snapshot is not None:
            take = gui.add_button("Snapshot the stereo pair")
            take.on_click(actions.on(lambda: snapshot(self._saved)))
        self.canvas = None if scene is None else _Canvas(scene, self._on_gesture)
        self.images = (
            {name: gui.add_image(_blank(), label=f"{name} window") for name in IMAGES}
            if scene is None
            else {}
        )
        decide = gui.add_button_group("Decide", ("Accept", "Reject", "Undo"))
        decide.on_click(self._on_decide)
        self.decide = decide
        self.mode = gui.add_dropdown(
            "a click does", CLICK_MODES, initial_value=FIT_MODE, hint="fit the circle to clicks, or brush"
        )
        self.brush_r = gui.add_slider("brush radius (px)", 0.0, 10.0, 0.5, 1.0)
        if scene is None:
            with gui.add_folder("Click at a pixel"):
                self.click_image = gui.add_dropdown("image", IMAGES, initial_value=IMAGES[0])
                self.click_u = gui.add_number("u (px)", 0.0, step=0.25)
                self.click_v = gui.add_number("v (px)", 0.0, step=0.25)
                here = gui.add_button("Click here")
                here.on_click(self._on_click_here)
        self.told = ""
        self.show()

    # ------------------------------------------------------------------ callbacks: enqueue only
    def _on_decide(self, event: viser.GuiEvent) -> None:
        choice = self.decide.value
        action = {"Accept": self.session.accept, "Reject": self.session.reject, "Undo": self.session.undo}[
            choice
        ]
        self.actions.act(event.client_id, lambda: self._then_show(action))

    def _on_click_here(self, event: viser.GuiEvent) -> None:
        point = [(float(self.click_u.value), float(self.click_v.value))]
        self._on_gesture(event.client_id, str(self.click_image.value), point)

    def _on_gesture(self, client_id: int | None, image: str, path_px: list[tuple[float, float]]) -> None:
        mode, radius = str(self.mode.value), float(self.brush_r.value)

        def gesture() -> None:
            self.told = apply_gesture(self.session, mode, image, path_px, radius)

        self.actions.act(client_id, lambda: self._then_show(gesture))

    def frame(self, client: viser.ClientHandle) -> None:
        """Frame a browser that joined the labelling page on the pair (once its canvas size is
        known: on its first camera message)."""
        canvas = self.canvas
        if canvas is None:
            return
        framed: list[bool] = []

        def first(camera: viser.CameraHandle) -> None:
            if not framed:
                framed.append(True)
                canvas.frame(camera)

        client.camera.on_update(first)

    def _saved(self, _folder: object) -> None:
        self.session.rescan()
        self.show()

    def _then_show(self, action: Callable[[], object]) -> None:
        try:
            action()
        finally:
            self.show()

    # ------------------------------------------------------------------ drawing
    def show(self) -> None:
        """Redraw the windows and the status from the session."""
        session = self.session
        tally = session.store.tally()
        if session.done or session.pair is None:
            self.status_md.content = f"**{session.status()}**  \n{tally.line()}"
            for handle in self.images.values():
                handle.image = _blank()
            return
        masks = session.masks()
        rgbs = (session.pair.rgb_left, session.pair.rgb_right)
        draft = session.draft
        if self.canvas is not None:
            arc = None if draft is None else draft.arc
            clicks = [] if draft is None else draft.clicks
            pictures = {
                name: canvas_picture(
                    rgb,
                    mask,
                    np.zeros((0, 2)) if arc is None else arc_pixels(arc, info),
                    click_pixels(clicks, name),
                    DISPLAY_SCALE,
                )
                for name, rgb, mask, info in zip(IMAGES, rgbs, masks, session.infos, strict=True)
            }
            self.canvas.show(pictures, rgbs[0].shape[1], rgbs[0].shape[0])
        for handle, rgb, mask in zip(self.images.values(), rgbs, masks, strict=False):  # none on a canvas
            handle.image = overlay(rgb, mask)
        proposed = (
            "the network's circle"
            if session.proposal and session.proposal.arc
            else "the network's mask (no circle)"
        )
        clicks_made = len(draft.clicks) if draft else 0
        self.status_md.content = (
            f"**{session.status()}**  \nproposed: {proposed}; "
            f"{draft.actions if draft else 0} edit(s) on this pair, {clicks_made} click(s)"
            + (f": {self.told}" if self.told and clicks_made else "")
            + f"  \n{tally.line()}"
        )
