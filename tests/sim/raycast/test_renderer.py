"""The ray-cast renderer: its pixels sit where the camera calibration says, its needle mask and
depth are the needle's, its appearances are seeded, and an empty scene shows no needle."""

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.core.transforms import inv_T, make_T
from houston.sim.raycast.appearance import RaycastAppearance
from houston.sim.raycast.drape import DrapeSpec, DrapeTexture
from houston.sim.raycast.effects import CameraEffects
from houston.sim.raycast.geometry import Sphere, TableTop
from houston.sim.raycast.renderer import RaycastRenderer, RenderQuality, prepare_scene
from houston.sim.raycast.scene import Part, RaycastScene, ToolMaterials
from houston.sim.raycast.shading import Environment, Material
from houston.sim.raycast.shadows import ShadowMapSpec
from houston.sim.world import SimWorld

SCALE = 0.5  # 640x360 cameras, same optics scaled
HIDDEN = make_T(p=np.array([0.0, 0.0, -1.0]))  # under the table


@pytest.fixture(scope="module")
def world():
    w = SimWorld(SimWorld().bench.with_camera_scale(SCALE))
    w.reset(3, seed=1, giver="PSM1")
    yield w
    w.close()


def ball_scene(centre: np.ndarray, radius_m: float) -> tuple[RaycastScene, RaycastAppearance]:
    """A white ball over a black table, lit evenly from every side, through a perfect camera."""
    black = DrapeSpec("paper", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.002, 0.0, 0.0, 0.05, 0)
    drape = DrapeTexture(black, 0.03, 0.03)
    white = Material((0.9, 0.9, 0.9), 0.0, 1.0)
    scene = RaycastScene(
        (TableTop(1.0, 1.0), Sphere(centre, radius_m)),  # the texture repeats its black
        (Part.TABLE, Part.CLUTTER),
        (Material((0.5, 0.5, 0.5), 0.0, 1.0), white),
        drape,
        -1,
    )
    even = Environment((1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    tools = ToolMaterials(white, white, white)
    appearance = RaycastAppearance((), even, white, 0.001, tools, black, 1.0, (), CameraEffects(exposure=0.5))
    return scene, appearance


def centroid(image: np.ndarray) -> np.ndarray:
    """(u, v) of the brightness-weighted centre of an image's bright blob."""
    grey = image.astype(float).mean(axis=2)
    weight = np.where(grey > 0.5 * grey.max(), grey, 0)
    v, u = np.mgrid[: grey.shape[0], : grey.shape[1]]
    return np.array([(u * weight).sum(), (v * weight).sum()]) / weight.sum()


def test_a_ball_lands_where_the_calibration_projects_it_with_the_baseline_disparity(world):
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    centre = np.array([0.004, -0.003, 0.03])
    scene, appearance = ball_scene(centre, 0.0015)
    prepared = prepare_scene(scene, (), ShadowMapSpec(np.zeros(3), 0.05, 16))
    renderer = RaycastRenderer()
    p_left = (inv_T(left.T_world_camera) @ np.r_[centre, 1.0])[:3]
    expected_l = left.info.project(p_left)[0]
    homogeneous = right.info.P @ np.r_[p_left, 1.0]  # the right P maps left-frame points, baseline in
    expected_r = homogeneous[:2] / homogeneous[2]
    p_right = (inv_T(right.T_world_camera) @ np.r_[centre, 1.0])[:3]
    np.testing.assert_allclose(right.info.project(p_right)[0], expected_r, atol=1e-9)
    disparity = left.fx * (-right.tx_m) / p_left[2]
    assert expected_l[0] - expected_r[0] == pytest.approx(disparity)
    found = []
    for model, expected in ((left, expected_l), (right, expected_r)):
        u0, v0 = int(expected[0]) - 20, int(expected[1]) - 15
        result = renderer.draw(prepared, appearance, model, Roi(u0, v0, 40, 30), seed=0, focus_m=p_left[2])
        seen = centroid(result.rgb) + np.array([u0, v0])
        assert np.linalg.norm(seen - expected) < 1.0, (model.name, seen, expected)
        found.append(seen)
    assert found[0][0] - found[1][0] == pytest.approx(disparity, abs=1.0)
    assert found[0][1] == pytest.approx(found[1][1], abs=0.5)  # rectified: same row


def test_the_needle_mask_and_depth_follow_the_projected_needle(world):
    renderer = RaycastRenderer(quality=RenderQuality(shadow_map_px=128))
    left = world.cameras["stereo_left"]
    result = renderer.render(world, left, seed=3)
    assert result.rgb.shape == (left.height, left.width, 3) and result.rgb.dtype == np.uint8
    curve_px, curve_z = left.project(world.needle_points_world())
    v, u = np.nonzero(result.needle_mask)
    assert len(u) > 30
    gap = np.linalg.norm(np.stack([u, v], 1)[:, None, :] - curve_px[None], axis=2)
    wire_px = left.fx * world.needle.wire_diameter_m / curve_z.min()
    assert gap.min(axis=1).max() < wire_px / 2 + 1.0  # every mask pixel is on the wire
    covered = gap.min(axis=0) < 1.0
    assert covered.mean() > 0.7  # most of the curve is in the mask (the jaws hide a little)
    nearest = gap.argmin(axis=1)
    depth_gap = result.depth_m[v, u] - curve_z[nearest]
    assert np.abs(depth_gap).max() < world.needle.wire_diameter_m  # the wire's near side
    assert (result.depth_m[~result.needle_mask] > 0).all()


@pytest.mark.slow
def test_a_window_shows_the_same_pixels_as_the_whole_frame(world):
    renderer = RaycastRenderer(quality=RenderQuality(shadow_map_px=128))
    left = world.cameras["stereo_left"]
    whole = renderer.render(world, left, seed=5)
    roi = Roi(200, 150, 96, 64)
    part = renderer.render(world, left, roi, seed=5)
    window = (slice(150, 214), slice(200, 296))
    np.testing.assert_array_equal(part.needle_mask, whole.needle_mask[window])
    np.testing.assert_allclose(part.depth_m, whole.depth_m[window], rtol=1e-6)
    # Up to sensor noise and JPEG, the images agree.
    assert np.abs(part.rgb.astype(int) - whole.rgb[window].astype(int)).mean() < 6


@pytest.mark.slow
def test_looks_and_images_are_seeded(world):
    renderer = RaycastRenderer(quality=RenderQuality(shadow_map_px=128))
    right = world.cameras["stereo_right"]
    roi = Roi(200, 150, 96, 64)
    a = renderer.render(world, right, roi, seed=7)
    b = RaycastRenderer(quality=RenderQuality(shadow_map_px=128)).render(world, right, roi, seed=7)
    c = renderer.render(world, right, roi, seed=8)
    np.testing.assert_array_equal(a.rgb, b.rgb)
    assert not np.array_equal(a.rgb, c.rgb)
    assert renderer.appearance(world, 7) == renderer.appearance(world, 7) != renderer.appearance(world, 8)


@pytest.mark.slow
def test_an_empty_scene_has_no_needle_pixels(world):
    renderer = RaycastRenderer(quality=RenderQuality(shadow_map_px=128))
    world.place_needle(HIDDEN)
    try:
        for name in ("stereo_left", "stereo_right"):
            assert not renderer.render(world, world.cameras[name], seed=2).needle_mask.any()
    finally:
        world.reset(3, seed=1, giver="PSM1")


def test_bad_quality_names_the_field():
    with pytest.raises(ConfigError, match=r"quality\.supersampling"):
        RenderQuality(supersampling=0)
