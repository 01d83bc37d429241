"""What the console draws: cloud colours, the fitted circle, poses in viser's convention."""

import numpy as np
import pytest

from houston.core.needle_state import NeedleState
from houston.core.transforms import make_T, quat_xyzw_to_R, rot_x, wxyz_to_xyzw
from houston.server.console.scene import (
    INLIER_RGB,
    OUTLIER_RGB,
    circle_points,
    circle_segments,
    cloud_colors,
    normal_segment,
    viser_pose,
)


def _state():
    cloud = np.random.default_rng(0).normal(size=(10, 3))
    mask = np.arange(10) < 6
    return NeedleState(
        True,
        center=np.array([0.0, 0.0, 0.05]),
        normal=np.array([0.0, 0.0, 2.0]),
        tip=np.array([0.01, 0.0, 0.05]),
        cloud=cloud,
        inlier_mask=mask,
    )


def test_cloud_is_float32_and_coloured_by_inlier():
    points, colors = cloud_colors(_state())
    assert points.dtype == np.float32 and colors.dtype == np.uint8
    assert (colors[:6] == INLIER_RGB).all() and (colors[6:] == OUTLIER_RGB).all()


def test_the_circle_has_the_radius_and_lies_in_the_needle_plane():
    ring = circle_points(_state(), 0.0125)
    assert np.allclose(np.linalg.norm(ring - [0, 0, 0.05], axis=1), 0.0125) and np.allclose(ring[:, 2], 0.05)
    assert circle_segments(ring).shape == (len(ring) - 1, 2, 3)
    np.testing.assert_allclose(normal_segment(_state(), 0.01)[0, 1], [0, 0, 0.06])
    assert circle_points(NeedleState(False), 0.01).shape == (0, 3)


def test_viser_pose_is_wxyz_and_position():
    T = make_T(rot_x(0.3), np.array([0.1, 0.2, 0.3]))
    wxyz, position = viser_pose(T)
    np.testing.assert_allclose(quat_xyzw_to_R(wxyz_to_xyzw(wxyz)), T[:3, :3], atol=1e-12)
    np.testing.assert_allclose(position, [0.1, 0.2, 0.3])


def test_panels_keep_a_windows_aspect_on_grey_and_are_never_black():
    from houston.server.console.scene import PANEL_FILL, PANEL_SIZE, panel_image, waiting_panel

    tall = np.full((200, 70, 3), 200, np.uint8)
    out = panel_image(tall)
    assert out.shape == (PANEL_SIZE[1], PANEL_SIZE[0], 3)
    filled = np.all(out == 200, axis=-1)
    rows, cols = np.nonzero(filled)
    assert rows.max() - rows.min() + 1 == PANEL_SIZE[1]  # scaled to the panel's height
    assert abs((cols.max() - cols.min() + 1) / PANEL_SIZE[1] - 70 / 200) < 0.02  # aspect kept
    assert np.all(out[0, 0] == PANEL_FILL)
    waiting = waiting_panel("no image yet")
    assert waiting.shape == out.shape and waiting.mean() > 60


def test_the_initial_view_is_on_the_stereo_cameras_side_and_follow_keeps_the_needle_centred():
    from houston.core.bench import load_bench_config
    from houston.server.console.scene import (
        FOLLOW_DISTANCE_M,
        SUPERVISE_DISTANCE_M,
        follow_view,
        initial_view,
    )

    T = load_bench_config().stereo.T_world_camera
    target = np.array([0.0, 0.0, 0.05])
    position, look_at, up = initial_view(T, target)
    p = np.array(position)
    to_camera, to_view = T[:3, 3] - target, p - target
    assert np.linalg.norm(to_view) == pytest.approx(SUPERVISE_DISTANCE_M)
    assert to_camera @ to_view > 0  # the camera's side
    assert np.allclose(np.cross(to_camera, to_view), 0, atol=1e-9) and up == (0.0, 0.0, 1.0)
    needle = np.array([0.01, -0.02, 0.06])
    new_position, new_look_at = follow_view(p, np.array(look_at), needle)
    assert np.allclose(new_look_at, needle)
    assert np.linalg.norm(new_position - needle) == pytest.approx(FOLLOW_DISTANCE_M)
    direction = (new_position - needle) / FOLLOW_DISTANCE_M
    assert np.allclose(direction, to_view / np.linalg.norm(to_view))  # seen from the same side
