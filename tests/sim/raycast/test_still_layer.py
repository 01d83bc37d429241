"""The still layer: what keeps still is drawn once and shadowed anew each frame, and the result
is the frame's own shading; the needle is looked for only where its wire can show."""

import numpy as np
import pytest

from houston.core.interfaces import Roi
from houston.core.transforms import inv_T
from houston.sim.raycast.appearance import RaycastAppearance
from houston.sim.raycast.drape import DrapeSpec, DrapeTexture
from houston.sim.raycast.effects import CameraEffects
from houston.sim.raycast.geometry import Sphere, TableTop
from houston.sim.raycast.pixels import pixel_rays
from houston.sim.raycast.renderer import RaycastRenderer, needle_band, prepare_scene
from houston.sim.raycast.scene import Part, RaycastScene, ToolMaterials
from houston.sim.raycast.shading import Environment, Material, PointLight
from houston.sim.raycast.shadows import ShadowMapSpec
from houston.sim.raycast.still_layer import id_edges
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def world():
    w = SimWorld(SimWorld().bench.with_camera_scale(0.5))
    w.reset(3, seed=1, giver="PSM1")
    yield w
    w.close()


def _ball_over_drape(part: Part) -> tuple[RaycastScene, RaycastAppearance]:
    """A grey ball (as `part`) 2 cm over a patterned drape, under one lamp that shadows it."""
    spec = DrapeSpec("woven", (0.2, 0.3, 0.6), (0.1, 0.15, 0.3), 0.002, 0.3, 0.2, 0.05, 3)
    grey = Material((0.5, 0.5, 0.5), 0.0, 0.6)
    scene = RaycastScene(
        (TableTop(0.3, 0.3), Sphere(np.array([0.0, 0.0, 0.02]), 0.008)),
        (Part.TABLE, part),
        (Material((0.5, 0.5, 0.5), 0.0, 0.8), grey),
        DrapeTexture(spec, 0.3, 0.3),
        -1,
    )
    lamp = PointLight((0.03, -0.05, 0.35), 0.01, (4.0, 4.0, 4.0))
    env = Environment((0.2, 0.2, 0.22), (0.05, 0.05, 0.05))
    appearance = RaycastAppearance(
        (lamp,), env, grey, 0.001, ToolMaterials(grey, grey, grey), spec, 0.8, (), CameraEffects()
    )
    return scene, appearance


def test_a_still_ball_drawn_from_the_layer_looks_as_a_moving_one_shaded_every_frame(world):
    left = world.cameras["stereo_left"]
    u, v = left.project(np.array([[0.0, 0.0, 0.02]]))[0][0]
    roi = Roi(int(u) - 48, int(v) - 40, 96, 80)
    spec = ShadowMapSpec(np.zeros(3), 0.1, 256)
    images = {}
    for part in (Part.CLUTTER, Part.JAW):
        scene, appearance = _ball_over_drape(part)
        prepared = prepare_scene(scene, appearance.lamps, spec)
        images[part] = RaycastRenderer().draw(prepared, appearance, left, roi, seed=0, focus_m=0.2).rgb
    still, moving = (images[p].astype(int) for p in (Part.CLUTTER, Part.JAW))
    # The ball and its shadow, each drawn one way: alike but at the ball's silhouette, where the
    # two ways supersample with other jitter.
    assert still.std() > 5  # there is a pattern, a ball and a shadow to compare
    z = (inv_T(left.T_world_camera) @ np.array([0.0, 0.0, 0.02, 1.0]))[2]
    radius_px = left.fx * 0.008 / z
    vv, uu = np.mgrid[roi.v0 : roi.v0 + roi.height, roi.u0 : roi.u0 + roi.width]
    rim = np.abs(np.hypot(uu - u, vv - v) - radius_px) < 2.5
    assert np.abs(still - moving)[~rim].max() <= 2
    assert np.abs(still - moving)[rim].mean() < 8


def test_the_needle_band_holds_every_pixel_the_wire_covers(world):
    renderer = RaycastRenderer()
    left = world.cameras["stereo_left"]
    scene = renderer.scene(world, 4)
    u, v = left.project(world.needle_points_world())[0].mean(axis=0)
    u0, v0, w, h = int(u) - 80, int(v) - 60, 160, 120
    band = needle_band(scene, left, u0, v0, w, h)
    vv, uu = np.mgrid[v0 : v0 + h, u0 : u0 + w]
    needle = scene.shapes[scene.needle_index]
    s = 4  # sub-pixel rays anywhere in each pixel
    offsets = (np.arange(s) + 0.5) / s - 0.5
    covered = np.zeros(h * w, bool)
    for du in offsets:
        for dv in offsets:
            dirs, _ = pixel_rays(left, uu.ravel() + du, vv.ravel() + dv)
            covered |= np.isfinite(needle.hit(left.T_world_camera[:3, 3], dirs, left.near_m))
    assert covered.sum() > 20
    assert not (covered & ~band).any()
    assert band.sum() < 0.25 * band.size  # and the band is narrow: most rays never meet the wire


def test_silhouettes_are_where_ids_change():
    ids = np.zeros((5, 6), int)
    ids[1:4, 2:4] = 7
    edge = id_edges(ids)
    assert edge[1, 2] and edge[1, 1] and not edge[0, 0] and not edge[2, 5]
    counts = np.zeros((5, 6), bool)
    assert not id_edges(ids, counts).any()  # nothing counts: no edge
