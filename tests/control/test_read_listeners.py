"""Taps behave like what they wrap and report every read and estimate."""

import numpy as np

from houston.control.read_listeners import ListenedCamera, ListenedObserver
from houston.core.interfaces import Camera, Roi
from houston.core.needle_state import NeedleState
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld


def test_a_tapped_camera_is_the_camera_and_reports_each_read():
    world = SimWorld()
    camera = SimCamera(world, "overhead")
    seen = []
    tapped = ListenedCamera("overhead", camera, lambda name, cam, image: seen.append((name, cam, image)))
    assert isinstance(tapped, Camera)
    np.testing.assert_array_equal(tapped.T_world_camera, camera.T_world_camera)
    assert tapped.info.width == camera.info.width
    image = tapped.read(Roi(10, 20, 30, 40))
    assert image.rgb.shape == (40, 30, 3) and seen == [("overhead", camera, image)]
    world.close()


def test_a_tapped_observer_reports_each_estimate():
    class Fixed:
        radius_m = 0.0125

        def observe(self, holder):
            return NeedleState(False, "nothing")

    seen = []
    tapped = ListenedObserver(Fixed(), seen.append)
    state = tapped.observe(None)
    assert tapped.radius_m == 0.0125 and seen == [state] and not state.found
