"""PSM kinematics on the generated URDF (pinocchio): forward, Jacobian, IK and tolerance-box IK.

Joint vector q is (6,): outer_yaw (rad), outer_pitch (rad), outer_insertion (m), outer_roll,
outer_wrist_pitch, outer_wrist_yaw (rad). Poses are (4, 4) `T_base_tip`: the dVRK control point
in the PSM base frame, what the dVRK reports as `local/measured_cp`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from houston.core.dh import PSM_LND_DH, DhJoint
from houston.core.errors import IKError
from houston.core.transforms import so3_log
from houston.core.urdf import JAW_JOINTS, TOOL_TIP_LINK, psm_urdf, psm_urdf_path

__all__ = ["BoxIkResult", "IkConfig", "PsmKinematics"]


@dataclass(frozen=True)
class IkConfig:
    """Damped-least-squares IK settings."""

    max_iterations: int = 150
    damping: float = 1e-5
    position_tolerance_m: float = 1e-5
    rotation_tolerance_rad: float = 1e-4
    position_weight: float = 10.0
    max_step: float = 0.25
    restarts: int = 12
    seed: int = 0
    # Tolerance-box IK, second pass: a weak pull toward the box centre, kept only if it costs
    # at most `box_centering_slack_rad` of rotation, so the tip stays near the target instead
    # of wandering to a box corner.
    box_centering_weight: float = 0.3
    box_centering_slack_rad: float = 0.01
    # Among solutions whose rotation errors differ by at most that slack, the one nearest the box
    # centre wins; the search stops early only at an exact one within `box_centred_m` of it.
    box_centred_m: float = 0.005

    def __post_init__(self) -> None:
        if self.max_iterations < 1 or self.restarts < 0:
            raise ValueError("IkConfig: max_iterations must be >= 1 and restarts >= 0")
        if min(self.damping, self.position_tolerance_m, self.rotation_tolerance_rad) <= 0:
            raise ValueError("IkConfig: damping and tolerances must be positive")


@dataclass(frozen=True)
class BoxIkResult:
    """Solution of the tolerance-box IK: joints, remaining rotational error (rad), tip offset (m)."""

    q: np.ndarray
    rotation_error_rad: float
    offset_m: np.ndarray


class PsmKinematics:
    """Kinematics of one PSM with the Large Needle Driver."""

    def __init__(self, dh: tuple[DhJoint, ...] = PSM_LND_DH, ik: IkConfig | None = None) -> None:
        self.dh = dh
        self.ik = ik or IkConfig()
        full = pin.buildModelFromUrdf(str(psm_urdf_path(psm_urdf(dh))))
        jaw_ids = [full.getJointId(name) for name in JAW_JOINTS]
        self._model = pin.buildReducedModel(full, jaw_ids, pin.neutral(full))
        self._data = self._model.createData()
        self._tip = self._model.getFrameId(TOOL_TIP_LINK)
        self.lower = np.array([j.lower for j in dh])
        self.upper = np.array([j.upper for j in dh])
        self.velocity_limit = np.array([j.velocity_limit for j in dh])
        names = [self._model.names[i] for i in range(1, self._model.njoints)]
        if names != [j.name for j in dh]:
            raise IKError(f"URDF joint order {names} does not match the DH table")

    def _check_q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (6,):
            raise ValueError(f"q must have shape (6,), got {q.shape}")
        return q

    def forward(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) pose of the control point in the PSM base frame at joints q (6,)."""
        q = self._check_q(q)
        pin.framesForwardKinematics(self._model, self._data, q)
        return self._data.oMf[self._tip].homogeneous.copy()

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """(6, 6) Jacobian [v; w] of the control point in base-frame axes: dp = J[:3] dq."""
        q = self._check_q(q)
        return pin.computeFrameJacobian(self._model, self._data, q, self._tip, pin.LOCAL_WORLD_ALIGNED).copy()

    def within_limits(self, q: np.ndarray, margin: float = 0.0) -> bool:
        """Whether q lies inside the joint limits shrunk by `margin`."""
        q = self._check_q(q)
        return bool(np.all(q >= self.lower + margin) and np.all(q <= self.upper - margin))

    def _solve(
        self,
        T_target: np.ndarray,
        q0: np.ndarray,
        box_lo: np.ndarray,
        box_hi: np.ndarray,
        centering: float = 0.0,
    ) -> tuple[np.ndarray, float, float]:
        """One DLS descent; returns q, position violation (m) and rotation error (rad). Inside
        the box the tip is pulled toward its centre with weight `centering` (per metre)."""
        cfg = self.ik
        q = np.clip(q0, self.lower, self.upper)
        R_t = T_target[:3, :3]
        p_t = T_target[:3, 3]
        pos_err = rot_err = np.inf
        for _ in range(cfg.max_iterations):
            T = self.forward(q)
            offset = T[:3, 3] - p_t
            violation = offset - np.clip(offset, box_lo, box_hi)
            e_rot = so3_log(T[:3, :3] @ R_t.T)
            pos_err, rot_err = float(np.linalg.norm(violation)), float(np.linalg.norm(e_rot))
            inside = offset - violation
            centred = centering * float(np.linalg.norm(inside)) < cfg.rotation_tolerance_rad
            if pos_err < cfg.position_tolerance_m and rot_err < cfg.rotation_tolerance_rad and centred:
                break
            J = self.jacobian(q)
            active = (np.abs(violation) > 0).astype(float)
            weight = np.where(active > 0, cfg.position_weight, centering)
            A = np.vstack([weight[:, None] * J[:3], J[3:]])
            e = np.concatenate([cfg.position_weight * violation + centering * inside, e_rot])
            dq = -np.linalg.solve(A.T @ A + cfg.damping * np.eye(6), A.T @ e)
            dq *= min(1.0, cfg.max_step / max(float(np.max(np.abs(dq))), 1e-12))
            q = np.clip(q + dq, self.lower, self.upper)
        else:  # out of iterations: the errors of the last step's joints, not of the one before
            T = self.forward(q)
            offset = T[:3, 3] - p_t
            pos_err = float(np.linalg.norm(offset - np.clip(offset, box_lo, box_hi)))
            rot_err = float(np.linalg.norm(so3_log(T[:3, :3] @ R_t.T)))
        return q, pos_err, rot_err

    def _seeds(self, q_seed: np.ndarray) -> list[np.ndarray]:
        rng = np.random.default_rng(self.ik.seed)
        span = self.upper - self.lower
        seeds = [np.clip(q_seed, self.lower, self.upper)]
        for _ in range(self.ik.restarts):
            seeds.append(self.lower + span * (0.15 + 0.7 * rng.random(6)))
        return seeds

    def inverse(self, T_target: np.ndarray, q_seed: np.ndarray) -> np.ndarray:
        """Joints (6,) within limits reaching T_target (4, 4) exactly; raises IKError otherwise."""
        zero = np.zeros(3)
        best = None
        for q0 in self._seeds(self._check_q(q_seed)):
            q, pos_err, rot_err = self._solve(T_target, q0, zero, zero)
            if pos_err < 10 * self.ik.position_tolerance_m and rot_err < 10 * self.ik.rotation_tolerance_rad:
                return q
            cost = pos_err * self.ik.position_weight + rot_err
            if best is None or cost < best[0]:
                best = (cost, pos_err, rot_err)
        assert best is not None
        raise IKError(
            f"no IK solution: best position error {best[1] * 1e3:.2f} mm, "
            f"rotation error {np.rad2deg(best[2]):.2f} deg"
        )

    def inverse_in_box(self, T_target: np.ndarray, box_size_m: np.ndarray, q_seed: np.ndarray) -> BoxIkResult:
        """Joints minimising rotational error to T_target while the tip stays in a box.

        The box (3,) sizes in metres (the paper: 0.06, 0.06, 0.08) is axis-aligned in the base
        frame and centred on T_target's position. Raises IKError if no solution keeps the tip
        inside the box.
        """
        half = np.asarray(box_size_m, dtype=float) / 2
        if half.shape != (3,) or np.any(half < 0):
            raise ValueError(f"box_size_m must be three non-negative sizes, got {box_size_m}")
        best: BoxIkResult | None = None
        for q0 in self._seeds(self._check_q(q_seed)):
            q, pos_err, rot_err = self._solve(T_target, q0, -half, half)
            if pos_err > 10 * self.ik.position_tolerance_m:
                continue
            q2, pos_err2, rot_err2 = self._solve(T_target, q, -half, half, self.ik.box_centering_weight)
            if (
                pos_err2 <= 10 * self.ik.position_tolerance_m
                and rot_err2 <= rot_err + self.ik.box_centering_slack_rad
            ):
                q, rot_err = q2, rot_err2
            offset = self.forward(q)[:3, 3] - T_target[:3, 3]
            slack = self.ik.box_centering_slack_rad
            if (
                best is None
                or rot_err < best.rotation_error_rad - slack
                or (
                    rot_err <= best.rotation_error_rad + slack
                    and np.linalg.norm(offset) < np.linalg.norm(best.offset_m)
                )
            ):
                best = BoxIkResult(q, rot_err, offset)
            if best.rotation_error_rad < self.ik.rotation_tolerance_rad and np.all(
                np.abs(best.offset_m) < self.ik.box_centred_m
            ):
                break
        if best is None:
            raise IKError("no IK solution keeps the tip inside the tolerance box")
        return best
