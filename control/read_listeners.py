"""Taps: a camera or needle observer that reports everything it gives the controller to a
listener (the console's live view, the trial recorder) and otherwise behaves the same."""

from __future__ import annotations

from collections.abc import Callable

from houston.control.needle_observer import Observer
from houston.core.interfaces import Arm, Camera, CameraImage, CameraWrapper, Roi
from houston.core.needle_state import NeedleState

__all__ = ["ListenedCamera", "ListenedObserver"]


class ListenedCamera(CameraWrapper):
    """A camera whose every read is passed to `on_read(name, camera, image)`."""

    def __init__(
        self, name: str, camera: Camera, on_read: Callable[[str, Camera, CameraImage], None]
    ) -> None:
        super().__init__(camera)
        self.name, self._on_read = name, on_read

    def read(self, roi: Roi | None = None) -> CameraImage:
        image = self._camera.read(roi)
        self._on_read(self.name, self._camera, image)
        return image


class ListenedObserver:
    """A needle observer whose every estimate is passed to `on_estimate(state)`."""

    def __init__(self, observer: Observer, on_estimate: Callable[[NeedleState], None]) -> None:
        self._observer, self._on_estimate = observer, on_estimate
        self.radius_m = observer.radius_m

    def observe(self, holder: Arm) -> NeedleState:
        state = self._observer.observe(holder)
        self._on_estimate(state)
        return state
