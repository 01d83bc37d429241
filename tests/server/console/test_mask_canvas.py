"""The labelling page's canvas as plain functions: the pair side by side in the scene, a click's
ray to a window pixel and back, the camera that shows the pair across the canvas, the picture of
a window with its mask, arc and clicks."""

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.server.console.mask_canvas import (
    MARGIN,
    CanvasLayout,
    canvas_picture,
    point_on_canvas,
)


def _project(position, look_at, up, fov, aspect, point):
    """Canvas fractions (x right, y down, 0..1) of a scene point seen by the camera."""
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    d = point - position
    z = d @ forward
    half_h = np.tan(fov / 2)
    return 0.5 + (d @ right) / z / (2 * half_h * aspect), 0.5 + (d @ down) / z / (2 * half_h)


def test_a_click_ray_lands_on_the_window_pixel_it_points_at():
    layout = CanvasLayout(256, 192)
    position = layout.camera(1400 / 852, np.radians(50))[0]
    for image in ("left", "right"):
        cx, cy, _ = layout.centre(image)
        target = np.array([cx + 0.3, cy - 0.2, 0.0])
        point = point_on_canvas(position, position + 0.01 * (target - position))
        assert point is not None
        u, v = layout.pixel(image, point)
        assert (u, v) == pytest.approx(((0.3 + 1.28) / 0.01 - 0.5, (cy - 0.2) / 0.01 - 0.5))
    assert point_on_canvas(np.array([0, 0, -1.0]), np.array([0, 0, -2.0])) is None  # away from it


def test_the_camera_shows_the_pair_across_the_canvas_width_from_the_top():
    layout = CanvasLayout(256, 192)
    aspect, fov = 1400 / 852, np.radians(50)
    position, look_at, up = layout.camera(aspect, fov)
    w, h = layout.size
    left_x = layout.centre("left")[0] - w / 2
    right_x = layout.centre("right")[0] + w / 2
    x0, y0 = _project(position, look_at, up, fov, aspect, np.array([left_x, 0.0, 0.0]))
    x1, y1 = _project(position, look_at, up, fov, aspect, np.array([right_x, h, 0.0]))
    assert x0 == pytest.approx(MARGIN, abs=1e-6) and x1 == pytest.approx(1 - MARGIN, abs=1e-6)
    assert y0 == pytest.approx(MARGIN * aspect, abs=1e-6) and y1 < 1
    with pytest.raises(HoustonError):
        layout.camera(0.0, fov)


def test_the_picture_tints_the_mask_and_marks_the_arc_and_clicks():
    rgb = np.full((20, 30, 3), 100, np.uint8)
    mask = np.zeros((20, 30), bool)
    mask[5, 5] = True
    arc = np.array([[2.0, 15.0], [25.0, 15.0]])
    picture = canvas_picture(rgb, mask, arc, [(10.0, 3.0)], scale=4)
    assert picture.shape == (80, 120, 3)
    assert tuple(picture[5 * 4 + 1, 5 * 4 + 1]) == (177, 70, 70)  # half the mask colour
    assert picture[15 * 4 + 1, 40:80].max() > 150  # the arc's centreline
    assert (picture[3 * 4 + 1, 40:48] != 100).any()  # the click's ring
    assert tuple(picture[0, 0]) == (100, 100, 100)
