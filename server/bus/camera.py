"""The cameras over the bus: one camera's images (`BusCamera`, rendered on request by a simulator
node, or the next frame of a robot's stream) and the stereo camera's own depth (`BusDepthCamera`).

Images are RGB (H, W, 3) uint8, depth (H, W) float32 m in the left camera's frame, a window
(`Roi`) in pixels of the full image; poses (4, 4) in the world frame (m).
"""

from __future__ import annotations

import numpy as np

from houston.core.bench import BenchConfig
from houston.core.errors import BusUnavailable, ConfigError, HoustonError
from houston.core.interfaces import CameraImage, CameraInfo, DepthImage, Roi
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode, msg_class
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import (
    CAMERA_INFO,
    CAMERA_TOPICS,
    IMAGE,
    SIM_RENDER,
    STEREO_DEPTH,
    image_key,
    info_key,
)

__all__ = ["BusCamera", "BusDepthCamera"]


def _inside(roi: Roi | None, width: int, height: int, what: str) -> Roi:
    """`roi` (the whole width x height image if None); HoustonError if it leaves the image."""
    roi = roi or Roi(0, 0, width, height)
    if roi.u0 < 0 or roi.v0 < 0 or roi.u0 + roi.width > width or roi.v0 + roi.height > height:
        raise HoustonError(f"window {roi} lies outside the {width}x{height} {what}")
    return roi


def _window(image: np.ndarray, roi: Roi | None, what: str) -> tuple[np.ndarray, Roi]:
    """The window `roi` of an (H, W, ...) image (all of it if None), copied; HoustonError if the
    window leaves the image."""
    roi = _inside(roi, image.shape[1], image.shape[0], what)
    return image[roi.slices()].copy(), roi


class BusCamera:
    """One camera over the bus; `read` returns an image taken after the call.

    On a simulator node (`rendered`), a read asks `sim/render` for just its window, rendered
    from the scene as it is when the node gets the request; on a robot it waits for the next
    frame of the camera's stream and crops it (the stream is subscribed at the first read)."""

    def __init__(
        self,
        connection: BusConnection,
        name: str,
        bench: BenchConfig,
        timeout_s: float = 10.0,
        rendered: bool = False,
    ) -> None:
        if name not in CAMERA_TOPICS:
            raise ConfigError(f"unknown camera {name!r}; expected one of {sorted(CAMERA_TOPICS)}")
        self.name = name
        self._conn = connection
        self._image_key, self._info_key = image_key(name), info_key(name)
        self._timeout_s = timeout_s
        self._rendered = rendered
        self._streaming = False
        config = bench.stereo if name.startswith("stereo") else bench.overhead
        T = config.T_world_camera
        if name == "stereo_right":
            T = T.copy()
            T[:3, 3] += T[:3, 0] * config.baseline_m
        self._T_world_camera = T
        connection.subscribe(self._info_key)

    @property
    def info(self) -> CameraInfo:
        key = self._info_key
        sample = self._conn.latest(key) or self._conn.wait_sample(key, 0, self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no {key} received")
        return rc.camera_info_from_msg(decode(sample[0], CAMERA_INFO))

    @property
    def T_world_camera(self) -> np.ndarray:
        return self._T_world_camera.copy()

    def read(self, roi: Roi | None = None) -> CameraImage:
        if self._rendered:
            return self._render(roi)
        key = self._image_key
        if not self._streaming:
            self._conn.subscribe(key)
            self._streaming = True
        sample = self._conn.wait_sample(key, self._conn.seq(key), self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no image on {key} within {self._timeout_s:.1f} s")
        msg = decode(sample[0], IMAGE)
        crop, roi = _window(rc.rgb_from_image(msg), roi, f"image of {self.name}")
        return CameraImage(crop, rc.stamp_s(msg.header), msg.header.frame_id, roi)

    def _render(self, roi: Roi | None) -> CameraImage:
        info = self.info
        window = _inside(roi, info.width, info.height, f"image of {self.name}")
        request = msg_class(SIM_RENDER.msg_type)(
            camera=self.name, u0=window.u0, v0=window.v0, width=window.width, height=window.height
        )
        msg = self._conn.query(SIM_RENDER.name, request, IMAGE, self._timeout_s)
        rgb = rc.rgb_from_image(msg)
        if rgb.shape[:2] != (window.height, window.width):
            raise BusUnavailable(f"{SIM_RENDER.name} answered {rgb.shape[1]}x{rgb.shape[0]} for {window}")
        return CameraImage(rgb, rc.stamp_s(msg.header), msg.header.frame_id, window)

    def close(self) -> None:
        """Stop receiving images (the simulator then stops rendering them)."""
        if self._streaming:
            self._conn.unsubscribe(self._image_key)
            self._streaming = False


class BusDepthCamera:
    """The stereo camera's own depth over the bus (`stereo/depth`, 32FC1 in the left camera's
    frame); subscribed at the first read, since producing it costs the camera side a matcher run
    per frame."""

    name = "stereo_depth"
    KEY = STEREO_DEPTH.name

    def __init__(self, connection: BusConnection, left: BusCamera, timeout_s: float = 10.0) -> None:
        self._conn, self._left, self._timeout_s = connection, left, timeout_s
        self._subscribed = False

    @property
    def info(self) -> CameraInfo:
        return self._left.info

    @property
    def T_world_camera(self) -> np.ndarray:
        return self._left.T_world_camera

    def read_depth(self, roi: Roi | None = None) -> DepthImage:
        if not self._subscribed:
            self._conn.subscribe(self.KEY)
            self._subscribed = True
        sample = self._conn.wait_sample(self.KEY, self._conn.seq(self.KEY), self._timeout_s)
        if sample is None:
            raise BusUnavailable(f"no depth on {self.KEY} within {self._timeout_s:.1f} s")
        msg = decode(sample[0], IMAGE)
        crop, roi = _window(rc.depth_from_image(msg), roi, "depth image")
        return DepthImage(crop, rc.stamp_s(msg.header), msg.header.frame_id, roi)

    def close(self) -> None:
        """Stop receiving depth."""
        if self._subscribed:
            self._conn.unsubscribe(self.KEY)
            self._subscribed = False
