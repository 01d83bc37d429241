"""The tool model: it refuses impossible sizes, and the URDF and the console's meshes are built from it."""

import dataclasses
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.core.tool import LND, LND_JAW, JawSpec, ToolSpec
from houston.core.urdf import psm_urdf
from houston.server.console.tool_geometry import tool_parts


@pytest.mark.parametrize(
    "field", ["length_m", "width_m", "thickness_m", "grip_depth_m", "velocity_limit", "acceleration_limit"]
)
@pytest.mark.parametrize("value", [0.0, -0.001, float("nan")])
def test_jaw_refuses_a_non_positive_size(field, value):
    with pytest.raises(ConfigError, match=field):
        JawSpec(**{field: value})


@pytest.mark.parametrize(
    "field", ["shaft_diameter_m", "shaft_length_m", "wrist_pitch_radius_m", "wrist_yaw_radius_m"]
)
@pytest.mark.parametrize("value", [0.0, -0.001, float("inf")])
def test_tool_refuses_a_non_positive_size(field, value):
    with pytest.raises(ConfigError, match=field):
        ToolSpec(**{field: value})


@pytest.mark.parametrize(
    "changes",
    [
        {"closed_rad": 1.2},  # closed wider than open
        {"open_rad": 1.5},  # open beyond the upper limit
        {"closed_rad": -0.8},  # closed below the lower limit
        {"grip_depth_m": 0.0102},  # the grip at (or beyond) the jaws' tips
    ],
)
def test_jaw_refuses_inconsistent_angles_and_grip(changes):
    with pytest.raises(ConfigError):
        JawSpec(**changes)


def test_wrist_and_jaws_must_fit_behind_the_shaft():
    with pytest.raises(ConfigError, match="wrist_pitch_radius_m"):
        ToolSpec(wrist_pitch_radius_m=0.005)
    with pytest.raises(ConfigError, match="jaw"):
        ToolSpec(jaw=JawSpec(width_m=0.009))


def test_the_model_is_one_frozen_instance():
    assert LND_JAW is LND.jaw
    assert LND == ToolSpec() and LND_JAW == JawSpec()
    with pytest.raises(dataclasses.FrozenInstanceError):
        LND.shaft_diameter_m = 0.008  # type: ignore[misc]
    T = np.eye(4)
    T[:3, 3] = [0.1, 0.2, 0.3]
    np.testing.assert_allclose(LND_JAW.grip_point(T), [0.1, 0.2, 0.3 + LND_JAW.grip_depth_m])


def _geometry(root: ET.Element, link: str, shape: str) -> list[ET.Element]:
    found = root.findall(f"./link[@name='{link}']/visual/geometry/{shape}")
    found += root.findall(f"./link[@name='{link}']/collision/geometry/{shape}")
    return found


def _urdf_sizes(tool: ToolSpec) -> dict[str, float]:
    """The shaft, wrist and jaw sizes (m) read back from the URDF's XML."""
    root = ET.fromstring(psm_urdf(tool=tool))
    shaft = _geometry(root, "outer_roll_link", "cylinder")
    pitch = _geometry(root, "outer_wrist_pitch_link", "sphere")
    yaw = _geometry(root, "outer_wrist_yaw_link", "sphere")
    jaws = _geometry(root, "jaw_1_link", "box") + _geometry(root, "jaw_2_link", "box")
    assert len(shaft) == len(pitch) == len(yaw) == 2 and len(jaws) == 4  # a visual and a collision each
    for group, key in ((shaft, "radius"), (shaft, "length"), (pitch, "radius"), (yaw, "radius")):
        assert len({float(e.get(key)) for e in group}) == 1
    assert len({e.get("size") for e in jaws}) == 1
    width, thickness, length = (float(v) for v in jaws[0].get("size").split())
    return {
        "shaft_diameter_m": 2 * float(shaft[0].get("radius")),
        "shaft_length_m": float(shaft[0].get("length")),
        "wrist_pitch_radius_m": float(pitch[0].get("radius")),
        "wrist_yaw_radius_m": float(yaw[0].get("radius")),
        "jaw_width_m": width,
        "jaw_thickness_m": thickness,
        "jaw_length_m": length,
    }


def _model_sizes(tool: ToolSpec) -> dict[str, float]:
    return {
        "shaft_diameter_m": tool.shaft_diameter_m,
        "shaft_length_m": tool.shaft_length_m,
        "wrist_pitch_radius_m": tool.wrist_pitch_radius_m,
        "wrist_yaw_radius_m": tool.wrist_yaw_radius_m,
        "jaw_width_m": tool.jaw.width_m,
        "jaw_thickness_m": tool.jaw.thickness_m,
        "jaw_length_m": tool.jaw.length_m,
    }


@pytest.mark.parametrize(
    "tool",
    [
        LND,
        ToolSpec(
            shaft_diameter_m=0.008,
            shaft_length_m=0.25,
            wrist_pitch_radius_m=0.0031,
            wrist_yaw_radius_m=0.0027,
            jaw=JawSpec(length_m=0.011, width_m=0.0021, thickness_m=0.0009),
        ),
    ],
)
def test_urdf_shapes_are_the_models(tool):
    assert _urdf_sizes(tool) == pytest.approx(_model_sizes(tool), rel=1e-12)


def test_the_urdf_keeps_the_simulators_sizes():
    # Every figure the README reports was measured on pybullet's render of these sizes (m).
    assert _urdf_sizes(LND) == pytest.approx(
        {
            "shaft_diameter_m": 0.0084,
            "shaft_length_m": 0.30,
            "wrist_pitch_radius_m": 0.0035,
            "wrist_yaw_radius_m": 0.003,
            "jaw_width_m": 0.0025,
            "jaw_thickness_m": 0.0012,
            "jaw_length_m": 0.0102,
        },
        rel=1e-12,
    )


def test_console_meshes_have_the_models_sizes():
    meshes = {p.name: p.mesh for p in tool_parts()}
    shaft = meshes["shaft"].vertices
    # The tube's vertices lie on its surface: the widest lies at half the diameter from its axis.
    assert 2 * np.linalg.norm(shaft[:, :2], axis=1).max() == pytest.approx(LND.shaft_diameter_m, rel=1e-9)
    assert np.ptp(shaft[:, 2]) == pytest.approx(LND.shaft_length_m, rel=1e-9)
    for name, radius in (("wrist_pitch", LND.wrist_pitch_radius_m), ("wrist_yaw", LND.wrist_yaw_radius_m)):
        np.testing.assert_allclose(np.linalg.norm(meshes[name].vertices, axis=1), radius, rtol=1e-9)
    for name in ("jaw_1", "jaw_2"):
        jaw = meshes[name].vertices
        np.testing.assert_allclose(
            np.ptp(jaw, axis=0), [LND_JAW.width_m, LND_JAW.thickness_m, LND_JAW.length_m], rtol=1e-9
        )
        assert jaw[:, 2].min() == pytest.approx(0.0, abs=1e-12)  # hinged at the control point
        np.testing.assert_allclose(jaw[:, :2].min(axis=0), -jaw[:, :2].max(axis=0), atol=1e-12)
