"""Cameras: renders agree with the pinhole projection, stereo geometry, windows, calibration."""

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.interfaces import Camera, Roi
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimOptions, SimWorld


@pytest.fixture(scope="module")
def world():
    w = SimWorld(load_bench_config().with_camera_scale(0.5), SimOptions())
    w.reset(3, seed=1)
    yield w
    w.close()


def dilate(mask, r=1):
    out = mask.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out |= np.roll(np.roll(mask, dy, 0), dx, 1)
    return out


@pytest.mark.parametrize("camera", ["stereo_left", "stereo_right", "overhead"])
def test_needle_renders_where_the_camera_model_projects_it(world, camera):
    result = world.render(camera)
    model = world.cameras[camera]
    uv, z = model.project(world.needle_points_world())
    px = np.round(uv).astype(int)
    inside = (px[:, 0] >= 0) & (px[:, 0] < model.width) & (px[:, 1] >= 0) & (px[:, 1] < model.height)
    assert inside.mean() > 0.5
    hits = dilate(result.needle_mask, 1)[px[inside, 1], px[inside, 0]]
    assert hits.mean() > 0.9
    depth = result.depth_m[result.needle_mask]
    assert np.median(depth) == pytest.approx(np.median(z[inside]), abs=3e-3)


def test_stereo_pair_is_rectified_with_the_baseline(world):
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    pts = world.needle_points_world()
    uv_l, z = left.project(pts)
    uv_r, _ = right.project(pts)
    np.testing.assert_allclose(uv_l[:, 1], uv_r[:, 1], atol=1e-9)
    np.testing.assert_allclose(uv_l[:, 0] - uv_r[:, 0], left.fx * 0.063 / z, rtol=1e-9)
    assert right.info.baseline_m == pytest.approx(0.063)
    assert left.info.baseline_m == 0.0


def test_window_render_equals_the_crop_of_the_full_image(world):
    full = world.render("stereo_left")
    roi = Roi(200, 100, 96, 64)
    part = world.render("stereo_left", roi)
    crop = full.rgb[roi.v0 : roi.v0 + roi.height, roi.u0 : roi.u0 + roi.width]
    assert part.rgb.shape == (64, 96, 3)
    assert np.mean(np.all(np.abs(part.rgb.astype(int) - crop) <= 2, axis=-1)) > 0.98


def test_camera_info_is_ros_shaped(world):
    info = world.cameras["stereo_right"].info.to_ros_dict()
    assert info["image_width"] == 640 and info["image_height"] == 360
    assert info["distortion_model"] == "plumb_bob"
    P = np.array(info["projection_matrix"]["data"]).reshape(3, 4)
    assert P[0, 3] == pytest.approx(-P[0, 0] * 0.063)
    assert info["camera_matrix"]["rows"] == 3


def test_sim_camera_implements_the_camera_interface(world):
    cam = SimCamera(world, "overhead")
    assert isinstance(cam, Camera)
    image = cam.read(Roi(0, 0, 32, 16))
    assert image.rgb.shape == (16, 32, 3) and image.rgb.dtype == np.uint8
    assert image.frame_id == "overhead_optical"
    with pytest.raises(KeyError):
        SimCamera(world, "nope")
