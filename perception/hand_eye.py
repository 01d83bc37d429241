"""Where an arm is in a camera's eyes, from a target it carries: the robot-world / hand-eye
problem solved as one least-squares fit over every corner of every pose.

An arm holds a calibration target (corners `c_j` known in the target's frame) and visits poses
`i`; its forward kinematics give `T_base_tool_i` (from the encoders: a few mm off the truth at
each pose, the cable error), the camera sees the corners at `p_ij` (stereo: triangulated, m in
its optical frame). The unknowns are the arm's base in the camera (`T_camera_base`, what a
bench file holds) and the target in the jaws (`T_tool_target`, known only roughly):

    p_ij = T_camera_base @ T_base_tool_i @ T_tool_target @ c_j

Levenberg-Marquardt on the twelve parameters from a starting guess (the bench file in use),
then the poses whose residual stands out dropped and the fit repeated; the cable error, random
from pose to pose, averages out over the poses (docs/calibration.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import CalibrationError
from houston.core.interfaces import CameraInfo
from houston.core.transforms import inv_T, make_T, rotation_angle, so3_exp

__all__ = [
    "MIN_POSES",
    "HandEyeFit",
    "PoseObservation",
    "base_in_camera",
    "fit_hand_eye",
    "kabsch",
    "perturbed",
]

# Levenberg-Marquardt: iterations, the finite-difference step (m and rad) and the stop (the
# step's size, m or rad). A pose is an outlier when its RMS residual exceeds OUTLIER_FACTOR times
# the median pose's and OUTLIER_FLOOR_M.
MAX_ITERATIONS = 50
STEP = 1e-6
CONVERGED = 1e-10
OUTLIER_FACTOR = 3.0
OUTLIER_FLOOR_M = 0.0005
# Corners a pose must show to pin the target's pose down (three, not on a line).
MIN_CORNERS = 3
# Poses a fit needs at least: 6 unknowns each for the base and the grip.
MIN_POSES = 6


@dataclass(frozen=True)
class PoseObservation:
    """One pose: the arm's tool in its base (4, 4) from the encoders, the target's corner ids
    seen (M,), and where the camera saw them: a stereo pair's triangulated points (M, 3), m in
    its optical frame, or one camera's pixels (M, 2) with its calibration."""

    T_base_tool: np.ndarray
    corner_ids: np.ndarray
    points_camera_m: np.ndarray | None = None
    pixels: np.ndarray | None = None
    camera: CameraInfo | None = None

    def __post_init__(self) -> None:
        if (self.points_camera_m is None) == (self.pixels is None) or (self.pixels is None) != (
            self.camera is None
        ):
            raise ValueError("a pose observation holds either points, or pixels and their camera")

    def errors_m(self, T_camera_target: np.ndarray, corners_target_m: np.ndarray) -> np.ndarray:
        """Where the fit puts the seen corners against where the camera saw them, m: (M, 3) for
        triangulated points, (M, 2) for a camera's pixels (their offset at the corner's depth, in
        its image plane)."""
        c = corners_target_m[self.corner_ids]
        predicted = c @ T_camera_target[:3, :3].T + T_camera_target[:3, 3]
        if self.points_camera_m is not None:
            return predicted - self.points_camera_m
        assert self.pixels is not None and self.camera is not None
        metres_per_px = predicted[:, 2] / self.camera.P[0, 0]
        offset = (self.camera.project(predicted) - self.pixels) * metres_per_px[:, None]
        return offset

    def seen_rotation(self, corners_target_m: np.ndarray) -> np.ndarray:
        """The target's orientation (3, 3) in the camera as these corners alone show it."""
        c = corners_target_m[self.corner_ids]
        if self.points_camera_m is not None:
            return kabsch(c, self.points_camera_m)[:3, :3]
        assert self.pixels is not None and self.camera is not None
        ok, rvec, _ = cv2.solvePnP(c, self.pixels, self.camera.P[:3, :3], None, flags=cv2.SOLVEPNP_IPPE)
        return so3_exp(rvec.ravel()) if ok else np.full((3, 3), np.nan)


@dataclass(frozen=True)
class HandEyeFit:
    """The fit: the arm's base in the camera (4, 4), the target in the jaws (4, 4), each pose's
    RMS corner residual (m) and rotation residual (rad: the target's orientation seen against
    the fit's), the poses kept (indices into the observations) and those dropped as outliers."""

    T_camera_base: np.ndarray
    T_tool_target: np.ndarray
    pose_rms_m: np.ndarray
    pose_rotation_rad: np.ndarray
    kept: tuple[int, ...]

    @property
    def dropped(self) -> tuple[int, ...]:
        """The poses not kept: too few corners seen, or outliers."""
        return tuple(i for i in range(len(self.pose_rms_m)) if i not in self.kept)

    @property
    def rms_m(self) -> float:
        """RMS corner residual over the kept poses, m."""
        return float(np.sqrt(np.mean(self.pose_rms_m[list(self.kept)] ** 2)))


def kabsch(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rigid transform (4, 4) taking points `source` (N, 3) onto `target` (N, 3) in the
    least-squares sense (N >= 3, not all on a line)."""
    cs, ct = source.mean(axis=0), target.mean(axis=0)
    U, _, Vt = np.linalg.svd((source - cs).T @ (target - ct))
    d = np.sign(np.linalg.det(Vt.T @ U.T))
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    return make_T(R, ct - R @ cs)


def perturbed(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    """`T` (4, 4) moved by `delta` (6,): translation (m) then rotation vector (rad), applied on
    the left."""
    return make_T(so3_exp(delta[3:]) @ T[:3, :3], T[:3, 3] + delta[:3])


def _residuals(
    params: np.ndarray,
    Z0: np.ndarray,
    X0: np.ndarray,
    poses: Sequence[PoseObservation],
    corners: np.ndarray,
) -> np.ndarray:
    Z, X = perturbed(Z0, params[:6]), perturbed(X0, params[6:])
    out = []
    for pose in poses:
        out.append(pose.errors_m(Z @ pose.T_base_tool @ X, corners).ravel())
    return np.concatenate(out)


def _solve(
    Z0: np.ndarray, X0: np.ndarray, poses: Sequence[PoseObservation], corners: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    params = np.zeros(12)
    damping = 1e-3
    r = _residuals(params, Z0, X0, poses, corners)
    for _ in range(MAX_ITERATIONS):
        J = np.empty((len(r), 12))
        for k in range(12):
            e = np.zeros(12)
            e[k] = STEP
            J[:, k] = (_residuals(params + e, Z0, X0, poses, corners) - r) / STEP
        H, g = J.T @ J, J.T @ r
        step = -np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-12), g)
        trial = _residuals(params + step, Z0, X0, poses, corners)
        if trial @ trial < r @ r:
            params, r, damping = params + step, trial, damping / 3
            if np.abs(step).max() < CONVERGED:
                break
        else:
            damping *= 10
            if damping > 1e8:
                break
    return perturbed(Z0, params[:6]), perturbed(X0, params[6:])


def _pose_residuals(
    Z: np.ndarray, X: np.ndarray, poses: Sequence[PoseObservation], corners: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    rms, angle = [], []
    for pose in poses:
        T = Z @ pose.T_base_tool @ X
        rms.append(np.sqrt(np.mean(np.sum(pose.errors_m(T, corners) ** 2, axis=1))))
        angle.append(rotation_angle(pose.seen_rotation(corners), T[:3, :3]))
    return np.array(rms), np.array(angle)


def fit_hand_eye(
    poses: Sequence[PoseObservation],
    corners_target_m: np.ndarray,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
    min_poses: int = MIN_POSES,
) -> HandEyeFit:
    """Fit `T_camera_base` and `T_tool_target` to the poses (each with >= MIN_CORNERS corners) from
    the guesses; poses whose residual stands out (`OUTLIER_FACTOR` times the median and above
    `OUTLIER_FLOOR_M`) are dropped once and the fit made again on the rest. CalibrationError
    when fewer than `min_poses` poses are left."""
    usable = [i for i, p in enumerate(poses) if len(p.corner_ids) >= MIN_CORNERS]
    if len(usable) < min_poses:
        raise CalibrationError(
            f"{len(usable)} poses with the target seen ({len(poses)} visited); at least {min_poses} needed"
        )
    corners = np.asarray(corners_target_m, float)
    Z, X = _solve(T_camera_base_guess, T_tool_target_guess, [poses[i] for i in usable], corners)
    rms, _ = _pose_residuals(Z, X, [poses[i] for i in usable], corners)
    bound = max(OUTLIER_FACTOR * float(np.median(rms)), OUTLIER_FLOOR_M)
    kept = [i for i, e in zip(usable, rms, strict=True) if e <= bound]
    if len(kept) < min_poses:
        raise CalibrationError(
            f"{len(kept)} poses left after dropping those with residuals above {1e3 * bound:.2f} mm; "
            f"at least {min_poses} needed"
        )
    if len(kept) < len(usable):
        Z, X = _solve(Z, X, [poses[i] for i in kept], corners)
    all_rms, all_angle = _pose_residuals_or_nan(Z, X, poses, corners)
    return HandEyeFit(Z, X, all_rms, all_angle, tuple(kept))


def _pose_residuals_or_nan(
    Z: np.ndarray, X: np.ndarray, poses: Sequence[PoseObservation], corners: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """`_pose_residuals`, NaN for the poses with fewer than `MIN_CORNERS` corners seen."""
    rms = np.full(len(poses), np.nan)
    angle = np.full(len(poses), np.nan)
    seen = [i for i, p in enumerate(poses) if len(p.corner_ids) >= MIN_CORNERS]
    r, a = _pose_residuals(Z, X, [poses[i] for i in seen], corners)
    rms[seen], angle[seen] = r, a
    return rms, angle


def base_in_camera(T_world_camera: np.ndarray, T_world_base: np.ndarray) -> np.ndarray:
    """A bench file's arm base in its camera's optical frame (4, 4)."""
    return inv_T(T_world_camera) @ T_world_base
