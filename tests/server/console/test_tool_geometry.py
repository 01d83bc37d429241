"""The console's PSM tool meshes: they sit where the kinematics put the arm, jaws open symmetrically,
and the needle tube follows the fitted circle."""

import numpy as np
import pytest

from houston.core.dh import PSM_LND_DH
from houston.core.psm import PsmKinematics
from houston.core.tool import LND, LND_JAW
from houston.core.transforms import rot_x
from houston.core.urdf import dh_link_transform
from houston.server.console.scene import DRAPE_RGB
from houston.server.console.tool_geometry import (
    CANNULA_LENGTH_M,
    PART_NAMES,
    ToolPart,
    needle_tube,
    part_poses,
    tool_parts,
)

LOWER = np.array([j.lower for j in PSM_LND_DH])
UPPER = np.array([j.upper for j in PSM_LND_DH])
L = LND_JAW.length_m


@pytest.fixture(scope="module")
def kinematics():
    return PsmKinematics()


def _random_q(n=6, seed=0):
    rng = np.random.default_rng(seed)
    return [LOWER + (UPPER - LOWER) * rng.random(6) for _ in range(n)]


def _parts() -> dict[str, ToolPart]:
    return {p.name: p for p in tool_parts()}


def _apply(T, points):
    return points @ T[:3, :3].T + T[:3, 3]


def _tip(T_base_jaw):
    return _apply(T_base_jaw, np.array([0.0, 0.0, L]))


def test_parts_are_closed_modest_and_steel_grey():
    parts = tool_parts()
    assert tuple(p.name for p in parts) == PART_NAMES
    assert tool_parts() is parts  # built once
    for part in parts:
        mesh = part.mesh
        assert len(mesh.faces) > 0 and len(mesh.faces) <= 2000, part.name
        assert mesh.is_watertight and mesh.is_winding_consistent, part.name
        assert mesh.volume > 0, part.name  # normals point out
        assert all(0 <= c <= 255 for c in part.rgb) and max(part.rgb) - min(part.rgb) < 60, part.name
    colours = {p.name: np.mean(p.rgb) for p in parts}
    assert colours["shaft"] < colours["jaw_1"] == colours["jaw_2"]
    assert abs(colours["jaw_1"] - np.mean(DRAPE_RGB)) > 20  # the jaws stand out on the drape


def test_shaft_is_the_simulators_8_4_mm_tube_along_its_z():
    lo, hi = _parts()["shaft"].mesh.bounds
    assert hi[0] - lo[0] == pytest.approx(LND.shaft_diameter_m, abs=1e-5)
    assert hi[1] - lo[1] == pytest.approx(LND.shaft_diameter_m, abs=1e-5)
    assert LND.shaft_diameter_m == pytest.approx(0.0084)
    assert lo[2] == pytest.approx(0.0) and hi[2] == pytest.approx(LND.shaft_length_m)


@pytest.mark.parametrize("q", _random_q())
def test_shaft_axis_passes_through_rcm_and_wrist_pitch(q):
    poses = part_poses(q, 0.3)
    T = poses["shaft"]
    origin, axis = T[:3, 3], T[:3, 2]
    T_pitch = np.eye(4)
    for joint, value in zip(PSM_LND_DH[:5], q[:5], strict=True):
        T_pitch = T_pitch @ dh_link_transform(joint, value)
    np.testing.assert_allclose(origin, T_pitch[:3, 3], atol=1e-9)  # starts at the wrist-pitch joint
    np.testing.assert_allclose(poses["wrist_pitch"][:3, 3], T_pitch[:3, 3], atol=1e-9)
    # The base origin (RCM) lies on the axis, toward +z of the shaft frame when inserted past it.
    along = -origin @ axis
    np.testing.assert_allclose(origin + along * axis, np.zeros(3), atol=1e-9)
    if q[2] > 0.02:
        assert along > 0
    length = _parts()["shaft"].mesh.bounds[1, 2]
    assert length - along > CANNULA_LENGTH_M  # runs out through the cannula at any insertion
    # The cannula sits at the RCM, coaxial with the shaft, pointing out of the patient.
    T_c = poses["cannula"]
    np.testing.assert_allclose(T_c[:3, 3], np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(T_c[:3, 2], axis, atol=1e-9)


@pytest.mark.parametrize("q", _random_q(seed=1))
def test_closed_jaw_tips_sit_at_the_control_point_plus_jaw_length(kinematics, q):
    T_cp = kinematics.forward(q)
    expected = T_cp[:3, 3] + L * T_cp[:3, 2]
    poses = part_poses(q, 0.0, kinematics)
    for name in ("jaw_1", "jaw_2"):
        assert np.linalg.norm(_tip(poses[name]) - expected) < 1e-3
        np.testing.assert_allclose(poses[name], T_cp, atol=1e-9)
        # The mesh reaches the tip: its far end lies at the jaw length from the hinge.
        verts = _apply(poses[name], _parts()[name].mesh.vertices)
        depth = (verts - T_cp[:3, 3]) @ T_cp[:3, 2]
        assert depth.max() == pytest.approx(L, abs=1e-9) and depth.min() > -1e-9
    # The jaw hinge lies on the wrist-yaw axis, which is the control point's x axis.
    T_yaw = poses["wrist_yaw"]
    np.testing.assert_allclose(T_yaw[:3, 3], T_cp[:3, 3], atol=1e-9)
    assert abs(T_yaw[:3, 2] @ T_cp[:3, 0]) == pytest.approx(1.0)


@pytest.mark.parametrize("q", _random_q(3, seed=2))
def test_jaws_open_monotonically_and_mirror_each_other(kinematics, q):
    T_cp = kinematics.forward(q)
    T_cp_inv = np.linalg.inv(T_cp)
    parts = _parts()
    gaps = []
    for jaw in np.linspace(0.0, LND_JAW.upper_rad, 8):
        poses = part_poses(q, jaw)
        gaps.append(np.linalg.norm(_tip(poses["jaw_1"]) - _tip(poses["jaw_2"])))
        assert gaps[-1] == pytest.approx(2 * L * np.sin(jaw / 2), abs=1e-9)
        # Both jaws in the control-point frame: jaw_2 is jaw_1 mirrored in y = 0.
        v1 = _apply(T_cp_inv @ poses["jaw_1"], parts["jaw_1"].mesh.vertices)
        v2 = _apply(T_cp_inv @ poses["jaw_2"], parts["jaw_2"].mesh.vertices)
        np.testing.assert_allclose(v1 * np.array([1.0, -1.0, 1.0]), v2, atol=1e-9)
        # Each turns by half the opening about the hinge (x) axis, opening along y.
        R1 = (T_cp_inv @ poses["jaw_1"])[:3, :3]
        np.testing.assert_allclose(R1, rot_x(jaw / 2), atol=1e-9)
        if jaw > 0:
            assert _tip(T_cp_inv @ poses["jaw_1"])[1] < 0 < _tip(T_cp_inv @ poses["jaw_2"])[1]
    assert np.all(np.diff(gaps) > 0)
    # A squeezing (negative) jaw shows closed jaws rather than crossed ones.
    squeezed = part_poses(q, LND_JAW.closed_rad)
    np.testing.assert_allclose(squeezed["jaw_1"], squeezed["jaw_2"], atol=1e-12)


def test_jaws_are_the_urdfs_boxes_about_the_hinge():
    for name in ("jaw_1", "jaw_2"):
        lo, hi = _parts()[name].mesh.bounds
        np.testing.assert_allclose(hi - lo, [LND_JAW.width_m, LND_JAW.thickness_m, L], atol=1e-12)
        np.testing.assert_allclose((lo + hi)[:2], 0.0, atol=1e-12)  # centred on the hinge axis


def test_poses_are_rigid_and_cover_every_part(kinematics):
    poses = part_poses(_random_q(1, seed=3)[0], 0.4, kinematics)
    assert set(poses) == set(PART_NAMES)
    for T in poses.values():
        assert T.shape == (4, 4)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
        assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])
    with pytest.raises(ValueError):
        part_poses(np.zeros(5), 0.0)


def _tube_case():
    rng = np.random.default_rng(4)
    center = rng.normal(size=3) * 0.05
    normal = rng.normal(size=3)
    normal /= np.linalg.norm(normal)
    start = np.cross(normal, rng.normal(size=3))
    return center, normal, start / np.linalg.norm(start)


def _in_plane(mesh, center, normal, start):
    d = mesh.vertices - center
    height = d @ normal
    planar = d - height[:, None] * normal
    other = np.cross(normal, start)
    angle = np.arctan2(planar @ other, planar @ start)  # about `normal` from `start`, rad
    angle = np.where(angle < -np.pi / 2, angle + 2 * np.pi, angle)  # in [-pi/2, 3pi/2)
    return height, np.linalg.norm(planar, axis=1), angle


@pytest.mark.parametrize("start_given", [True, False])
def test_needle_tube_lies_on_the_circle(start_given):
    center, normal, start = _tube_case()
    r, w = 0.0125, 0.0004
    mesh = needle_tube(center, normal, r, w, start if start_given else None, 3 * np.pi / 4)
    assert 0 < len(mesh.faces) <= 2000
    assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
    height, radial, _ = _in_plane(mesh, center, normal, start)
    assert np.all(np.abs(height) <= w + 1e-9)
    assert np.all(radial >= r - w - 1e-9) and np.all(radial <= r + w + 1e-9)
    distance = np.linalg.norm(mesh.vertices - center, axis=1)
    assert np.all(distance >= r - w - 1e-9) and np.all(distance <= r + w + 1e-9)
    if not start_given:  # a full torus: its volume is 2 pi^2 R r^2, to the faceting
        assert mesh.volume == pytest.approx(2 * np.pi**2 * r * w**2, rel=0.1)


def test_a_half_arc_spans_half_the_circle():
    center, normal, start = _tube_case()
    r, w = 0.02, 0.0005
    mesh = needle_tube(center, normal, r, w, start, np.pi)
    _, _, angle = _in_plane(mesh, center, normal, start)
    slack = w / r + 1e-6
    assert angle.min() >= -slack and angle.max() <= np.pi + slack
    assert angle.min() == pytest.approx(0.0, abs=slack) and angle.max() == pytest.approx(np.pi, abs=slack)
    # Turning the other way (negative arc) spans the other half: a half turn about -normal.
    other = needle_tube(center, normal, r, w, start, -np.pi)
    _, _, angle = _in_plane(other, center, -normal, start)
    assert angle.min() >= -slack and angle.max() <= np.pi + slack
    assert angle.max() == pytest.approx(np.pi, abs=slack)
    assert other.volume > 0 and other.is_watertight


def test_needle_tube_rejects_bad_input():
    center, normal, start = _tube_case()
    with pytest.raises(ValueError):
        needle_tube(center, normal, 0.01, 0.02, start, 1.0)
    with pytest.raises(ValueError):
        needle_tube(center, np.zeros(3), 0.01, 0.001, start, 1.0)
    with pytest.raises(ValueError):
        needle_tube(center, normal, 0.01, 0.001, normal, 1.0)
    with pytest.raises(ValueError):
        needle_tube(center, normal, 0.01, 0.001, start, 0.0)
