"""Coarse-to-fine segmentation: the boxes around coarse candidates, the settings, and the masks
against the plain segmenter's on a rendered full frame."""

import cv2
import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception.coarse_fine import (
    Box,
    CoarseFineConfig,
    CoarseFineSegmenter,
    candidate_boxes,
    full_frame_segmenter,
)
from houston.perception.segnet import SIDE_MULTIPLE, Segmenter
from houston.sim.world import SimWorld


@pytest.mark.parametrize(
    "field, value",
    [
        ("factor", 0),
        ("factor", 9),
        ("min_candidate_px", 0),
        ("small_factor", -1),
        ("small_factor", 9),
        ("candidate_threshold", 0.0),
        ("candidate_threshold", 1.0),
        ("margin_px", -1),
        ("margin_px", 257),
        ("max_boxes", 0),
        ("max_boxes", 65),
        ("max_area_fraction", 0.0),
        ("max_area_fraction", 1.5),
        ("min_pixels", -1),
    ],
)
def test_config_out_of_range_is_refused_naming_the_field(field, value):
    with pytest.raises(ConfigError, match=field):
        CoarseFineConfig(**{field: value})


def test_boxes_take_the_margin_start_on_the_pooling_grid_and_merge_when_close():
    coarse = np.zeros((90, 160), np.float32)
    coarse[40, 50] = 0.9
    coarse[40, 53] = 0.9  # 3 coarse px away: boxes overlap, one box
    coarse[10, 158] = 0.3  # far: its own box, less probable
    cfg = CoarseFineConfig(factor=2, candidate_threshold=0.2, margin_px=10)
    boxes = candidate_boxes(coarse, (180, 320), cfg)
    assert len(boxes) == 2
    near, far = boxes
    assert near.y0 <= 80 - 10 and near.y1 >= 82 + 10 and near.x0 <= 100 - 10 and near.x1 >= 108 + 10
    assert far.x1 == 320 and far.y0 == 8  # clipped to the image, aligned down to the grid
    for box in boxes:
        assert box.y0 % SIDE_MULTIPLE == 0 and box.x0 % SIDE_MULTIPLE == 0
    assert candidate_boxes(coarse, (180, 320), CoarseFineConfig(candidate_threshold=0.95)) == []


def test_speckle_gets_no_box_and_a_detector_runs_the_coarse_pass():
    coarse = np.zeros((90, 160), np.float32)
    coarse[40, 20:60] = 0.9  # a 40 px arc piece
    coarse[10, 150] = coarse[70, 100] = 0.9  # single-pixel speckle
    assert len(candidate_boxes(coarse, (90, 160), CoarseFineConfig(factor=1, margin_px=4))) == 3
    boxes = candidate_boxes(coarse, (90, 160), CoarseFineConfig(factor=1, margin_px=4, min_candidate_px=4))
    assert len(boxes) == 1 and boxes[0].x0 <= 20 and boxes[0].x1 >= 60

    class Fake:
        threshold = 0.5

        def __init__(self, value):
            self.value, self.shapes = value, []

        def probabilities(self, *images):
            self.shapes += [im.shape[:2] for im in images]
            out = []
            for im in images:
                p = np.full(im.shape[:2], self.value, np.float32)
                if self.value < 0.5:  # the detector: a candidate at the centre only
                    p[:] = 0
                    p[im.shape[0] // 2, im.shape[1] // 2] = 0.9
                out.append(p)
            return out

    fine, detector = Fake(0.8), Fake(0.0)
    cf = CoarseFineSegmenter(fine, CoarseFineConfig(factor=1, margin_px=8, min_pixels=0), detector)
    mask = cf(np.zeros((64, 96, 3), np.uint8))
    assert detector.shapes == [(64, 96)]  # factor 1: the detector sees the image as it is
    assert fine.shapes == [(20, 20)]  # the box: centre +- 8 px, aligned to the grid
    assert mask.sum() == 400 and mask[32, 48]
    # below min_pixels: whole, or at small_factor when one is set
    fine.shapes, detector.shapes = [], []
    cfg = CoarseFineConfig(factor=2, margin_px=8, min_pixels=10_000)
    whole = CoarseFineSegmenter(fine, cfg, detector)
    assert (
        whole(np.zeros((64, 96, 3), np.uint8)).all() and fine.shapes == [(64, 96)] and detector.shapes == []
    )
    fine.shapes = []
    small = CoarseFineConfig(factor=2, small_factor=1, margin_px=8, min_pixels=10_000)
    CoarseFineSegmenter(fine, small, detector)(np.zeros((64, 96, 3), np.uint8))
    assert detector.shapes == [(64, 96)] and fine.shapes == [(20, 20)]


def test_box_count_and_area_are_capped_the_most_probable_kept():
    coarse = np.zeros((100, 100), np.float32)
    for i, p in enumerate((0.5, 0.9, 0.7)):
        coarse[10 + 40 * i, 50] = p
    shape = (400, 400)
    one = candidate_boxes(coarse, shape, CoarseFineConfig(factor=4, margin_px=8, max_boxes=1))
    assert len(one) == 1 and one[0].y0 <= 4 * 50 < one[0].y1  # the 0.9 candidate's box
    small = CoarseFineConfig(factor=4, margin_px=8, max_area_fraction=0.006)  # two 20x20 boxes
    capped = candidate_boxes(coarse, shape, small)
    assert [b.y0 for b in capped] == [192, 352]  # the 0.9 and the 0.7 candidates
    assert sum(b.area for b in capped) <= 0.006 * 400 * 400
    huge = candidate_boxes(coarse, shape, CoarseFineConfig(factor=4, margin_px=8, max_area_fraction=0.001))
    assert len(huge) == 1  # the most probable box is kept whatever its area


def test_boxes_overlap_and_union():
    a, b = Box(0, 8, 0, 8), Box(4, 12, 4, 12)
    assert a.overlaps(b) and not a.overlaps(Box(8, 12, 0, 8))
    assert a.union(b) == Box(0, 12, 0, 12) and a.area == 64


def test_small_images_are_segmented_whole_as_the_plain_segmenter_does():
    plain = Segmenter(threads=1)
    rgb = np.random.default_rng(0).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    coarse_fine = CoarseFineSegmenter(plain)
    np.testing.assert_array_equal(coarse_fine(rgb), plain(rgb))
    assert coarse_fine.last_boxes == [[Box(0, 48, 0, 64)]]
    assert full_frame_segmenter(plain).__class__ is CoarseFineSegmenter
    blind = lambda rgb: np.zeros(rgb.shape[:2], bool)  # noqa: E731
    assert full_frame_segmenter(blind) is blind


@pytest.fixture(scope="module")
def frame():
    world = SimWorld()
    world.reset(0, seed=0)
    rendered = world.render("stereo_left")
    world.close()
    return rendered.rgb, rendered.needle_mask


@pytest.mark.slow
def test_on_a_full_frame_the_mask_is_the_plain_one_near_the_needle_and_zero_far_away(frame):
    rgb, needle = frame
    plain = Segmenter(threads=2)
    coarse_fine = CoarseFineSegmenter(plain, CoarseFineConfig(factor=2))
    p_plain, p_fine = plain.probabilities(rgb)[0], coarse_fine.probabilities(rgb)[0]
    near = cv2.dilate(needle.astype(np.uint8), np.ones((9, 9), np.uint8)) > 0
    assert needle.sum() > 50 and (p_plain[near] > plain.threshold).sum() > 50
    np.testing.assert_allclose(p_fine[near], p_plain[near], atol=1e-4)
    inside = np.zeros(rgb.shape[:2], bool)
    for box in coarse_fine.last_boxes[0]:
        inside[box.y0 : box.y1, box.x0 : box.x1] = True
    assert not inside.all() and inside.mean() < coarse_fine.config.max_area_fraction
    assert (p_fine[~inside] == 0).all()
    assert (coarse_fine(rgb) == (p_fine > plain.threshold)).all()
    left, right = coarse_fine.pair(rgb, rgb[:, ::-1].copy())
    np.testing.assert_array_equal(left, coarse_fine(rgb))
    assert right.shape == rgb.shape[:2]
