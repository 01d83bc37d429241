"""How a needle sits in the jaws that hold it, against the poses single handovers start from: the
scorer's measure of what a chain's grasps did to the needle (issue 40's "why a chain ends").

Every single handover starts from one of the paper's 28 configurations (`houston.sim.
configurations`): the wire square across the jaws (along the jaw frame's x) at the grip depth,
held at the end of the arc or 30 deg inward, the needle's plane turned about the wire by a
multiple of 30 deg. A handover in a chain starts from wherever the last grasp left the needle.
`in_hand_pose` says where that is (along the arc, how deep, how tilted) and how far it lies from
the nearest start configuration's orientation; the presentation can turn the holding wrist, but
none of these: they are fixed until the needle is grasped again. Ground truth, for the scorer.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import cache

import numpy as np

from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, rotation_angle
from houston.sim.configurations import N_CONFIGURATIONS, StartConfiguration, T_jaw_needle, grip_angle_rad
from houston.sim.needle import NeedleSpec

__all__ = ["InHandPose", "in_hand_from_truth", "in_hand_pose", "start_poses"]

# The two jaws are alike: a hold turned half a turn about the jaws' length (z) is the same hold.
_JAWS_SWAPPED = np.diag([-1.0, -1.0, 1.0])
_ALIKE_RAD = np.deg2rad(0.5)  # wire frames this close are the same crossing of the jaws
_ARC_SAMPLES = 2001  # centreline samples searched for the grip point: ~0.01 mm apart on a 12.5 mm needle


@dataclass(frozen=True)
class InHandPose:
    """The needle in the jaws. `arc_mm`: arc length from the tip to the held point (the
    centreline point nearest the jaws' axis); `depth_mm`: how far along the jaws that point
    is; `tilt_deg`: the wire's angle off the jaws' x axis there (0 in every start
    configuration); `config_id`: the start configuration whose wire crosses the jaws most nearly
    as this one does (the wire's own frame at the held point: its tangent, the way to the
    centre, the needle's normal; either jaw on either side, the jaws being alike);
    `off_start_deg`: the rotation between the two (at most 15 deg about the wire between two
    configurations, their omegas being 30 deg apart); `off_start_arc_mm`: the held
    point's arc offset from that configuration's (+: toward the tail)."""

    arc_mm: float
    depth_mm: float
    tilt_deg: float
    config_id: int
    off_start_deg: float
    off_start_arc_mm: float

    def to_json(self) -> dict[str, float | int]:
        return {k: (round(v, 2) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def start_poses(needle: NeedleSpec) -> list[np.ndarray]:
    """T_jaw_needle (4, 4) of each of the 28 start configurations, by id."""
    return [
        T_jaw_needle(StartConfiguration.from_id(c), needle, LND_JAW.grip_depth_m)
        for c in range(N_CONFIGURATIONS)
    ]


@cache
def _start_crossings(needle: NeedleSpec) -> tuple[tuple[np.ndarray, float], ...]:
    """Per start configuration, by id: its wire frame in the jaws (3, 3) and its grip's arc angle
    (rad), once per needle."""
    phis = [grip_angle_rad(StartConfiguration.from_id(c), needle) for c in range(N_CONFIGURATIONS)]
    return tuple(
        (_grasp_frame_in_jaw(S, needle, phi), phi) for S, phi in zip(start_poses(needle), phis, strict=True)
    )


def _grasp_frame_in_jaw(T_jaw_needle_now: np.ndarray, needle: NeedleSpec, phi: float) -> np.ndarray:
    """The wire's own frame at arc angle `phi` (x the tangent, y toward the centre, z the
    needle's normal) in the jaw frame (3, 3): how the wire crosses the jaws there, whatever
    point of the arc it is."""
    p, t = needle.point(phi), needle.tangent(phi)
    inward = -p / np.linalg.norm(p)
    return np.asarray(T_jaw_needle_now, float)[:3, :3] @ np.column_stack([t, inward, np.cross(t, inward)])


def in_hand_pose(T_jaw_needle_now: np.ndarray, needle: NeedleSpec) -> InHandPose:
    """Where `needle` sits in the jaws at T_jaw_needle_now (4, 4: the needle frame in the jaw
    frame of the arm holding it)."""
    T = np.asarray(T_jaw_needle_now, dtype=float)
    angles = np.linspace(0.0, needle.arc_rad, _ARC_SAMPLES)
    points = needle.point(angles) @ T[:3, :3].T + T[:3, 3]
    i = int(np.argmin(points[:, 0] ** 2 + points[:, 1] ** 2))
    phi = float(angles[i])
    grasp = _grasp_frame_in_jaw(T, needle, phi)
    tilt = float(np.degrees(np.arccos(np.clip(abs(grasp[0, 0]), 0.0, 1.0))))  # the tangent's x
    starts = _start_crossings(needle)
    offsets = [min(rotation_angle(grasp, G), rotation_angle(grasp, _JAWS_SWAPPED @ G)) for G, _ in starts]
    # Configurations that differ only in where along the arc they hold (end or 30 deg inward)
    # cross the jaws alike: of those, the one held nearest this point along the arc.
    alike = [c for c, off in enumerate(offsets) if off <= min(offsets) + _ALIKE_RAD]
    nearest = min(alike, key=lambda c: abs(phi - starts[c][1]))
    phi_start = starts[nearest][1]
    return InHandPose(
        1e3 * phi * needle.radius_m,
        1e3 * float(points[i, 2]),
        tilt,
        nearest,
        float(np.degrees(offsets[nearest])),
        float(1e3 * (phi - phi_start) * needle.radius_m),
    )


def in_hand_from_truth(
    T_world_tool: np.ndarray, T_world_needle: np.ndarray, needle: NeedleSpec
) -> InHandPose:
    """`in_hand_pose` from the true tool and needle poses (4, 4, world) of the simulator."""
    return in_hand_pose(inv_T(np.asarray(T_world_tool, float)) @ np.asarray(T_world_needle, float), needle)
