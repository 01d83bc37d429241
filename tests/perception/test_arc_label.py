"""Arc labels: the known-radius circle's arc in the left optical frame, drawn into both images of a
rectified pair at the wire's width; its edits and brush strokes."""

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.needle_state import NeedleState
from houston.core.transforms import make_T, rot_x
from houston.perception.arc_label import ArcLabel, Stroke, arc_mask, label_masks, mask_iou

FX, BASELINE_M = 700.0, 0.063


def _infos() -> tuple[CameraInfo, CameraInfo]:
    K = np.array([[FX, 0, 160.0], [0, FX, 120.0], [0, 0, 1]])
    P_l = np.column_stack([K, np.zeros(3)])
    # The right window cut where the needle 20 cm away shows, as `stereo_windows` cuts it.
    K_r = K.copy()
    K_r[0, 2] += FX * BASELINE_M / 0.2
    P_r = np.column_stack([K_r, np.array([-FX * BASELINE_M, 0.0, 0.0])])
    return (
        CameraInfo(320, 240, K, P_l, "left"),
        CameraInfo(320, 240, K_r, P_r, "right"),
    )


def _arc(wire_m: float = 0.0008) -> ArcLabel:
    T = make_T(rot_x(2.4), np.array([0.0, 0.0, 0.2]))  # tilted toward the camera, 20 cm away
    return ArcLabel.from_pose(T, 0.0125, np.pi, wire_m)


def test_an_arc_runs_from_its_tip_along_the_circle():
    arc = _arc()
    points = arc.points(50)
    np.testing.assert_allclose(np.linalg.norm(points - arc.center_m, axis=1), 0.0125)
    np.testing.assert_allclose((points - arc.center_m) @ arc.normal, 0.0, atol=1e-12)
    np.testing.assert_allclose(points[0], arc.center_m + 0.0125 * arc.x_axis)
    again = ArcLabel.from_json(arc.to_json())
    np.testing.assert_allclose(again.points(), arc.points())


def test_the_mask_lies_where_the_arc_projects_in_each_image_and_as_wide_as_the_wire():
    left, right = _infos()
    arc = _arc()
    mid = arc.with_ends(1.5, 1.6).points(3)[1]
    masks = {}
    for info in (left, right):
        h = info.P @ np.r_[mid, 1.0]
        u, v = h[:2] / h[2]
        mask = arc_mask(arc, info, (240, 320))
        masks[info.frame_id] = mask
        assert mask[round(v) - 1 : round(v) + 2, round(u) - 1 : round(u) + 2].any()  # the arc's middle
    # The same arc in both, at the disparity its depth gives less the windows' offset.
    assert mask_iou(masks["left"], masks["right"]) > 0.1
    assert masks["left"].sum() == pytest.approx(masks["right"].sum(), rel=0.2)
    # As wide as the wire shows: its length in pixels times its width at the nearest point.
    uv = left.project(arc.points(400))
    length_px = np.linalg.norm(np.diff(uv, axis=0), axis=1).sum()
    width_px = FX * 0.0008 / arc.points(400)[:, 2].min()
    assert masks["left"].sum() == pytest.approx(length_px * width_px, rel=0.15)
    thick = arc_mask(_arc(wire_m=0.002), left, (240, 320))
    assert thick.sum() > 1.8 * masks["left"].sum()


def test_edits_keep_what_they_do_not_change():
    arc = _arc()
    moved = arc.moved(np.array([0.001, 0.0, 0.0]))
    np.testing.assert_allclose(moved.points() - arc.points(), np.tile([0.001, 0, 0], (96, 1)))
    turned = arc.turned(arc.x_axis, 0.3)
    np.testing.assert_allclose(turned.center_m, arc.center_m)
    assert np.degrees(np.arccos(turned.normal @ arc.normal)) == pytest.approx(np.degrees(0.3))
    shorter = arc.with_ends(0.0, 1.0)
    np.testing.assert_allclose(shorter.points()[0], arc.points()[0])
    with pytest.raises(HoustonError, match="end"):
        arc.with_ends(1.0, 0.5)


def test_strokes_paint_and_erase_after_the_arc():
    left, right = _infos()
    base = (np.zeros((240, 320), bool), np.zeros((240, 320), bool))
    paint = Stroke("left", ((10.0, 10.0), (20.0, 10.0)), 2.0, True)
    arc = _arc()
    drawn = arc_mask(arc, right, (240, 320))
    v, u = np.argwhere(drawn)[0]
    erase = Stroke("right", ((float(u), float(v)),), 3.0, False)
    mask_l, mask_r = label_masks(arc, base, (paint, erase), (left, right))
    assert mask_l[10, 10] and mask_l[10, 20] and not mask_l[30, 30]
    assert not mask_r[v, u] and (drawn & ~mask_r).sum() > 0
    network = (np.eye(240, 320, dtype=bool), np.zeros((240, 320), bool))
    assert label_masks(None, network, (), (left, right))[0].sum() == 240  # no arc: the network's
    assert Stroke.from_json(paint.to_json()) == paint
    with pytest.raises(HoustonError, match="image"):
        Stroke("middle", ((0.0, 0.0),), 1.0, True)


def test_a_found_state_gives_the_arc_its_inliers_span():
    arc = _arc().with_ends(0.0, 2.0)
    cloud = arc.points(40)
    state = NeedleState(
        True,
        center=arc.center_m,
        normal=arc.normal,
        tip=cloud[0],
        inliers=40,
        points=40,
        cloud=cloud,
        inlier_mask=np.ones(40, bool),
    )
    found = ArcLabel.from_state(state, 0.0125, 0.0008)
    assert found is not None
    assert found.start_rad == pytest.approx(0.0, abs=1e-9) and found.end_rad == pytest.approx(2.0)
    np.testing.assert_allclose(found.points(), arc.points(), atol=1e-9)
    assert ArcLabel.from_state(NeedleState(False, "none"), 0.0125, 0.0008) is None
