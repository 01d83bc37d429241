"""Generate the PSM URDF from the DH table, so pinocchio, pybullet and viser load the same model.

Each DH row becomes one joint whose origin is `RotX(alpha) TransX(a) RotZ(theta) TransZ(d)` and
whose axis is z; the control point is a fixed `tool_tip_link`; the two jaws turn about its x axis.
The links' shapes (shaft, wrist balls, jaw boxes) come from the tool model, `houston.core.tool`.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import numpy as np

from houston.core.dh import PSM_LND_DH, TOOLTIP_R, DhJoint, JointType
from houston.core.tool import LND, ToolSpec
from houston.core.transforms import R_to_rpy, make_T, rot_x, rot_z

__all__ = [
    "JAW_JOINTS",
    "LINK_NAMES",
    "SHAFT_LENGTH_M",
    "SHAFT_RADIUS_M",
    "TOOL_TIP_LINK",
    "dh_link_transform",
    "psm_urdf",
    "psm_urdf_path",
    "shaft_sign",
]

LINK_NAMES: tuple[str, ...] = ("base_link", *tuple(f"{j.name}_link" for j in PSM_LND_DH))
TOOL_TIP_LINK = "tool_tip_link"
JAW_JOINTS = ("jaw_1", "jaw_2")

# The shaft tube's radius and length (m), as the ray caster's scene reads them.
SHAFT_RADIUS_M = LND.shaft_diameter_m / 2
SHAFT_LENGTH_M = LND.shaft_length_m


def dh_link_transform(joint: DhJoint, q: float = 0.0) -> np.ndarray:
    """(4, 4) transform of one modified-DH link at joint value q."""
    theta = joint.theta_rad + (q if joint.joint_type is JointType.REVOLUTE else 0.0)
    d = joint.d_m + (q if joint.joint_type is JointType.PRISMATIC else 0.0)
    T_alpha = make_T(rot_x(joint.alpha_rad))
    T_a = make_T(p=np.array([joint.a_m, 0.0, 0.0]))
    T_theta = make_T(rot_z(theta))
    T_d = make_T(p=np.array([0.0, 0.0, d]))
    return T_alpha @ T_a @ T_theta @ T_d


def _origin(T: np.ndarray) -> str:
    xyz = " ".join(f"{v:.17g}" for v in T[:3, 3])
    rpy = " ".join(f"{v:.17g}" for v in R_to_rpy(T[:3, :3]))
    return f'<origin xyz="{xyz}" rpy="{rpy}"/>'


def _inertial(mass_kg: float = 0.05) -> str:
    i = 1e-5
    return (
        f'<inertial><mass value="{mass_kg}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        f'<inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>'
    )


def _geometry(shape: str, T: np.ndarray, material: str) -> str:
    body = f"{_origin(T)}<geometry>{shape}</geometry>"
    return f'<visual>{body}<material name="{material}"/></visual><collision>{body}</collision>'


def shaft_sign(dh: tuple[DhJoint, ...]) -> float:
    """+1 if the shaft runs along +z of the roll link toward the remote centre of motion, else -1."""
    T = np.eye(4)
    q_mid = [0.0, 0.0, 0.1, 0.0, 0.0, 0.0]
    for joint, q in zip(dh[:4], q_mid, strict=False):
        T = T @ dh_link_transform(joint, q)
    rcm_in_roll = np.linalg.inv(T) @ np.array([0.0, 0.0, 0.0, 1.0])
    return float(np.sign(rcm_in_roll[2]))


def psm_urdf(dh: tuple[DhJoint, ...] = PSM_LND_DH, tool: ToolSpec = LND, name: str = "psm_lnd") -> str:
    """URDF text of a PSM with the given DH table and tool."""
    materials = (
        '<material name="shaft"><color rgba="0.12 0.12 0.13 1"/></material>'
        '<material name="metal"><color rgba="0.72 0.72 0.74 1"/></material>'
    )
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">', materials]
    sign = shaft_sign(dh)
    jaw = tool.jaw
    visuals = {
        "outer_roll_link": _geometry(
            f'<cylinder radius="{tool.shaft_diameter_m / 2}" length="{tool.shaft_length_m}"/>',
            make_T(p=np.array([0.0, 0.0, sign * tool.shaft_length_m / 2])),
            "shaft",
        ),
        "outer_wrist_pitch_link": _geometry(
            f'<sphere radius="{tool.wrist_pitch_radius_m}"/>', np.eye(4), "metal"
        ),
        "outer_wrist_yaw_link": _geometry(
            f'<sphere radius="{tool.wrist_yaw_radius_m}"/>', np.eye(4), "metal"
        ),
    }
    for link in LINK_NAMES:
        parts.append(f'<link name="{link}">{_inertial()}{visuals.get(link, "")}</link>')
    for parent, child, joint in zip(LINK_NAMES[:-1], LINK_NAMES[1:], dh, strict=True):
        kind = "revolute" if joint.joint_type is JointType.REVOLUTE else "prismatic"
        parts.append(
            f'<joint name="{joint.name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/>{_origin(dh_link_transform(joint))}<axis xyz="0 0 1"/>'
            f'<limit lower="{joint.lower}" upper="{joint.upper}" effort="100" '
            f'velocity="{joint.velocity_limit}"/></joint>'
        )
    parts.append(f'<link name="{TOOL_TIP_LINK}">{_inertial(0.001)}</link>')
    parts.append(
        f'<joint name="tool_tip" type="fixed"><parent link="{LINK_NAMES[-1]}"/>'
        f'<child link="{TOOL_TIP_LINK}"/>{_origin(make_T(TOOLTIP_R))}</joint>'
    )
    jaw_box = make_T(p=np.array([0.0, 0.0, jaw.length_m / 2]))
    for jaw_joint in JAW_JOINTS:
        parts.append(
            f'<link name="{jaw_joint}_link">{_inertial(0.001)}'
            + _geometry(f'<box size="{jaw.width_m} {jaw.thickness_m} {jaw.length_m}"/>', jaw_box, "metal")
            + "</link>"
        )
        parts.append(
            f'<joint name="{jaw_joint}" type="revolute"><parent link="{TOOL_TIP_LINK}"/>'
            f'<child link="{jaw_joint}_link"/><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<axis xyz="1 0 0"/><limit lower="{-jaw.upper_rad}" upper="{jaw.upper_rad}" '
            f'effort="10" velocity="{jaw.velocity_limit}"/></joint>'
        )
    parts.append("</robot>\n")
    return "\n".join(parts)


def psm_urdf_path(text: str | None = None) -> Path:
    """Path of the generated URDF, written once per content into the temp directory."""
    text = psm_urdf() if text is None else text
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / f"houston-{digest}" / "psm_lnd.urdf"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return path
