"""The bench as shapes: tools posed by the DH chain, the needle where the world has it."""

import numpy as np
import pytest

from houston.core.tool import LND, LND_JAW
from houston.sim.raycast.drape import DrapeSpec, DrapeTexture
from houston.sim.raycast.geometry import Cylinder, NeedleArc
from houston.sim.raycast.scene import (
    CLUTTER_SHAPES,
    SHAFT_PIECES,
    ClutterSpec,
    Part,
    ToolMaterials,
    build_scene,
    tool_shapes,
)
from houston.sim.raycast.shading import Material
from houston.sim.world import SimWorld

STEEL = Material((0.6, 0.6, 0.6), 1.0, 0.2)


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    w.reset(5, seed=2, giver="PSM2")
    yield w
    w.close()


def test_the_shaft_runs_through_the_remote_centre_and_the_jaws_reach_the_grip(world):
    arm = world.arms["PSM1"]
    shapes = tool_shapes(arm.T_world_base, arm.q_true, arm.jaw_rad)
    shaft = [s for s, part in shapes if part is Part.SHAFT]
    assert all(isinstance(s, Cylinder) for s in shaft)
    axis_T = shaft[0].T  # type: ignore[attr-defined]
    rcm = arm.T_world_base[:3, 3]
    along = axis_T[:3, 2]
    off_axis = (rcm - axis_T[:3, 3]) - ((rcm - axis_T[:3, 3]) @ along) * along
    assert np.linalg.norm(off_axis) < 1e-9
    jaws = [s for s, part in shapes if part is Part.JAW]
    assert len(jaws) == 2
    grip = LND_JAW.grip_point(world.T_world_tool_true("PSM1"))
    for jaw in jaws:
        assert np.linalg.norm(jaw.bound_center - grip) < LND_JAW.length_m


def test_the_tool_is_drawn_at_the_tool_models_sizes(world):
    """Shaft, wrist pins and jaws at `houston.core.tool.LND`'s sizes, drawn the ray caster's way."""
    arm = world.arms["PSM1"]
    shapes = tool_shapes(arm.T_world_base, arm.q_true, 0.0)  # closed jaws, each on its side of y = 0
    shaft = [s for s, part in shapes if part is Part.SHAFT and isinstance(s, Cylinder)]
    assert len(shaft) == SHAFT_PIECES and {s.radius for s in shaft} == {LND.shaft_diameter_m / 2}
    assert sum(s.z1 - s.z0 for s in shaft) == pytest.approx(LND.shaft_length_m)
    _clevis, pitch_pin, yaw_pin = (s for s, part in shapes if part is Part.WRIST and isinstance(s, Cylinder))
    for pin, radius in ((pitch_pin, LND.wrist_pitch_radius_m), (yaw_pin, LND.wrist_yaw_radius_m)):
        assert pin.radius == radius and pin.z1 - pin.z0 == pytest.approx(2 * radius)
    # Across the jaws just past the hinge: the model's width (along x) and both jaws' thickness (y).
    jaws = [s for s, part in shapes if part is Part.JAW]
    T = world.T_world_tool_true("PSM1")
    at = T[:3, 3] + 1e-4 * T[:3, 2]
    for axis, size in ((T[:3, 0], LND_JAW.width_m), (T[:3, 1], 2 * LND_JAW.thickness_m)):
        near = min(float(j.hit(at - 0.01 * axis, axis[None])[0]) for j in jaws)
        far = min(float(j.hit(at + 0.01 * axis, -axis[None])[0]) for j in jaws)
        assert 0.02 - near - far == pytest.approx(size, rel=0.01)


def test_the_needle_shape_is_the_worlds_needle(world):
    drape = DrapeTexture(DrapeSpec("paper", (0.3,) * 3, (0.3,) * 3, 0.002, 0.1, 0.0, 0.05, 0), 0.02, 0.02)
    clutter = tuple(
        ClutterSpec(kind, 0.01, (0.1, 0.05 * i), 0.3, Material((0.2, 0.4, 0.1), 0.0, 0.5))
        for i, kind in enumerate(sorted(CLUTTER_SHAPES))
    )
    scene = build_scene(world, ToolMaterials(STEEL, STEEL, STEEL), STEEL, 0.001, drape, 0.8, clutter)
    needle = scene.shapes[scene.needle_index]
    assert isinstance(needle, NeedleArc) and scene.parts[scene.needle_index] is Part.NEEDLE
    points = world.needle_points_world()
    angles = np.linspace(0.0, world.needle.arc_rad, len(points))  # tip to tail, as the world samples it
    assert np.abs(needle.distance(points) + needle.wire_radius(angles)).max() < 1e-9  # on the axis
    assert needle.wire_radius(angles[-1:])[0] == world.needle.wire_diameter_m / 2
    assert scene.parts.count(Part.CLUTTER) == len(CLUTTER_SHAPES)
    assert scene.table_index == 0 and scene.parts.count(Part.JAW) == 4
    for shape, part in zip(scene.shapes, scene.parts, strict=True):
        if part is Part.CLUTTER:
            assert shape.bound_center[2] > 0  # on the table, not in it
