"""What the console draws: cloud colours, the fitted circle, poses in viser's convention."""

import numpy as np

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
