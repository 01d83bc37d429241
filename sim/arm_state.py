"""One simulated arm as the world holds it (`ArmState`): its motors' motion and jaw, the cable
error between motors and true joints, the simulated jaw encoder, and its pybullet body.

Joints (6,) are rad and m, the jaw angle rad (the angle between the two jaws); the base poses
(4, 4) are in the world frame (m): where the arm truly is, and where the controller is told.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from houston.core.tool import LND_JAW
from houston.sim.cable_error import CableErrorConfig, CableErrorModel
from houston.sim.grasp import GraspRule
from houston.sim.jaw_encoder import JawEncoder, JawEncoderConfig
from houston.sim.motion import JointMotion, TrajectoryLimits

if TYPE_CHECKING:
    from pybullet_utils.bullet_client import BulletClient

__all__ = ["ArmState"]


class ArmState:
    """Motors, jaw, cable error and pybullet body (`uid`, in the world's client `p`) of one arm;
    `trajectory`, `cable`, `jaw_encoder` and `grasp` are the world's options for it."""

    def __init__(
        self,
        index: int,
        mount_T: np.ndarray,
        home: np.ndarray,
        uid: int,
        p: BulletClient,
        trajectory: TrajectoryLimits,
        cable: CableErrorConfig,
        jaw_encoder: JawEncoderConfig,
        grasp: GraspRule,
    ) -> None:
        self.index = index
        self.T_world_base = mount_T  # where the arm truly is
        self.T_world_base_believed = mount_T  # where the controller is told it is
        self.home = home
        self.uid = uid
        traj = trajectory
        self.motion = JointMotion(home, np.array(traj.velocity), np.array(traj.acceleration))
        self.jaw = JointMotion(
            np.array([LND_JAW.open_rad]), np.array([traj.jaw_velocity]), np.array([traj.jaw_acceleration])
        )
        self.cable = CableErrorModel(cable, index, 0)
        self.encoder = JawEncoder(jaw_encoder, index, 0)
        self.held_angle = grasp.contact_angle_rad
        self.q_true = home.copy()
        self.jaw_peak = LND_JAW.open_rad
        self.joint_index: dict[str, int] = {}
        for j in range(p.getNumJoints(uid)):
            self.joint_index[p.getJointInfo(uid, j)[1].decode()] = j
        # Link index -> the URDF's RGBA, what a style's tool tint multiplies.
        self.link_rgba: dict[int, tuple[float, ...]] = {
            int(shape[1]): tuple(shape[7]) for shape in p.getVisualShapeData(uid)
        }

    @property
    def jaw_rad(self) -> float:
        """The jaw angle now (rad): the angle between the two jaws."""
        return float(self.jaw.q[0])
