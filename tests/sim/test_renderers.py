"""The renderer registry: names, lookup, and each renderer drawing the same scene state."""

import cv2
import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.sim.look import LAB_A, Look
from houston.sim.pinhole import CameraModel
from houston.sim.render_interface import DrawnWorld, RenderResult
from houston.sim.renderers import ALL_RENDERERS, RENDERERS, make_renderer, renderer_names
from houston.sim.world import SimOptions, SimWorld


def test_names_and_lookup():
    assert {"pybullet", "raycast"} <= set(RENDERERS)
    assert renderer_names(ALL_RENDERERS) == tuple(RENDERERS)
    assert renderer_names("raycast") == ("raycast",)
    for name in RENDERERS:
        assert make_renderer(name).name == name
    with pytest.raises(ConfigError, match="renderer"):
        renderer_names("blender")
    with pytest.raises(ConfigError, match="renderer"):
        make_renderer("blender")


class _Recording:
    """Draws as pybullet does, noting each read's camera, seed and frame."""

    name = "recording"

    def __init__(self) -> None:
        self.reads: list[tuple[str, int, int | None]] = []

    def render(
        self,
        world: DrawnWorld,
        model: CameraModel,
        roi: Roi | None = None,
        seed: int = 0,
        frame: int | None = None,
    ) -> RenderResult:
        self.reads.append((model.name, seed, frame))
        return world.render_model(model, roi)


def test_a_world_draws_by_the_renderer_it_is_given_or_else_its_looks():
    bench = SimWorld().bench.with_camera_scale(0.1)
    assert SimWorld(bench).renderer.name == "pybullet"
    assert SimWorld(bench, SimOptions(look=LAB_A)).renderer.name == LAB_A.renderer
    recording = _Recording()
    world = SimWorld(bench, SimOptions(look=Look(seed=7)), renderer=recording)
    world.reset(3, seed=1)
    world.step(2)
    result = world.render("stereo_left")
    roi = world.cameras["stereo_left"].full_roi
    assert result.rgb.shape == (roi.height, roi.width, 3)
    assert recording.reads == [("stereo_left", 7, round(world.time_s * 1e3))]
    world.close()


@pytest.mark.slow
def test_every_renderer_sees_the_needle_in_the_same_pixels():
    world = SimWorld(SimWorld().bench.with_camera_scale(0.5))
    world.reset(3, seed=1, giver="PSM1")
    left = world.cameras["stereo_left"]
    u, v = left.project(world.needle_points_world())[0].mean(axis=0)
    roi = Roi(int(u) - 40, int(v) - 30, 80, 60)
    masks = {}
    for name in RENDERERS:
        result = make_renderer(name).render(world, left, roi, seed=1)
        assert result.rgb.shape == (60, 80, 3) and result.roi == roi
        masks[name] = result.needle_mask
    np.testing.assert_array_equal(
        masks["pybullet"], make_renderer("pybullet").render(world, left, roi).needle_mask
    )
    a, b = masks["pybullet"], masks["raycast"]
    assert a.sum() > 20 and b.sum() > 20
    # The same wire, 1-2 px wide: each mask's pixels lie within a pixel of the other's.
    grow = np.ones((3, 3), np.uint8)
    assert (a & cv2.dilate(b.astype(np.uint8), grow).astype(bool)).sum() > 0.9 * a.sum()
    assert (b & cv2.dilate(a.astype(np.uint8), grow).astype(bool)).sum() > 0.9 * b.sum()
    world.close()
