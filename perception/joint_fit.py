"""The joint correction's fit: where the arm's joints really are, learned from the calibration
plate's corners with the arm's base (`houston.core.joint_correction`).

The hand-eye problem (`perception.hand_eye`) with the encoders' forward kinematics replaced by
the corrected ones:

    p_ij = T_camera_base @ FK(q_i + W.T @ features(q_i, d_i)) @ T_tool_target @ c_j

over every corner `j` of every pose `i` (encoder joints `q_i`, last-move directions `d_i`), in
two stages of Levenberg-Marquardt: the base with the plate's grip held at its holder's nominal,
then the weights `W` (with a ridge) with both held. The Jacobian in `W` is the kinematics' own
(finite differences in the joints) times the features. The base is fitted first, and kept,
because away from the calibration's poses the correction fades out (`ArmCorrection.trust`) and
the base must then stand on its own. Which degree and ridge is chosen by held-out error: k
folds of poses, each fitted without its fold and scored on it (`choose_correction`), against
the same folds with no correction at all (`registration_held_out`); the fit's residual itself
never decides.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from houston.core.errors import CalibrationError, ConfigError
from houston.core.joint_correction import MAX_DEGREE, ArmCorrection, feature_count
from houston.core.psm import PsmKinematics
from houston.perception.hand_eye import PoseObservation, perturbed

__all__ = [
    "CorrectionChoice",
    "CorrectionFit",
    "CorrectionFitConfig",
    "HeldOut",
    "JointPose",
    "choose_correction",
    "fit_correction",
    "folds_of",
    "held_out",
    "held_out_errors",
    "normalisation",
    "registration_fit",
    "registration_held_out",
    "support_radius",
]

# Levenberg-Marquardt: iterations, the finite-difference step in the joints and the pose (rad, m),
# the starting damping and the stop on the relative fall of the cost.
MAX_ITERATIONS = 40
STEP = 1e-6
DAMPING = 1e-3
CONVERGED = 1e-9
# Smallest normalisation scale per joint (rad; m for insertion): a joint the poses hardly move
# is not blown up into a large feature.
_MIN_SCALE = np.array([1e-3, 1e-3, 1e-4, 1e-3, 1e-3, 1e-3])
# The percentile of the poses' nearest-neighbour distances that is the support's radius.
SUPPORT_PERCENTILE = 50
# A ridge that holds the weights at zero: the fit of the base and the grip alone.
NO_CORRECTION_RIDGE = 1e12


@dataclass(frozen=True)
class JointPose:
    """One calibration pose: the encoder joints (6,) at the look, each joint's last-move
    direction (6,: -1, 0, +1) and what the camera saw (its `T_base_tool` is not used here)."""

    q_encoder: np.ndarray
    direction: np.ndarray
    seen: PoseObservation


@dataclass(frozen=True)
class CorrectionFitConfig:
    """The candidates the held-out error chooses among and how it is measured."""

    correction_degrees: tuple[int, ...] = (1, 2, 3)
    """polynomial degrees of the joint offset to try, each in 0..4"""
    correction_ridges: tuple[float, ...] = (1e-4, 1e-3, 1e-2)
    """ridge weights on the offset's weights to try, m^2 per rad^2 (m^2 per m for insertion), each > 0"""
    correction_folds: int = 5
    """folds of poses for the held-out error, 3..20"""
    correction_seed: int = 0
    """seed of the folds' shuffle, an integer >= 0"""

    def __post_init__(self) -> None:
        if not self.correction_degrees or any(not 0 <= d <= MAX_DEGREE for d in self.correction_degrees):
            raise ConfigError(
                f"--correction-degrees must each be within 0..{MAX_DEGREE}, got {self.correction_degrees}"
            )
        if not self.correction_ridges or any(not r > 0 for r in self.correction_ridges):
            raise ConfigError(f"--correction-ridges must each be positive, got {self.correction_ridges}")
        if not 3 <= self.correction_folds <= 20:
            raise ConfigError(f"--correction-folds must be within 3..20, got {self.correction_folds}")
        if self.correction_seed < 0:
            raise ConfigError("--correction-seed must be >= 0")


@dataclass(frozen=True)
class CorrectionFit:
    """A fit: the base in the camera (4, 4), the plate in the jaws (4, 4), the correction's
    degree, normalisation (6,), (6,), weights (F, 6), its poses' encoder joints (N, 6) and
    spacing (`houston.core.joint_correction.ArmCorrection`), and the RMS of the corner residuals'
    coordinates (m)."""

    T_camera_base: np.ndarray
    T_tool_target: np.ndarray
    degree: int
    centre: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    support: np.ndarray
    radius: float
    rms_m: float

    def correction(
        self, T_world_camera: np.ndarray, held_out_mm: dict[str, float] | None = None
    ) -> ArmCorrection:
        """The correction as its file holds it, the base put in the world by the camera's pose."""
        return ArmCorrection(
            self.degree,
            self.centre,
            self.scale,
            self.weights,
            T_world_camera @ self.T_camera_base,
            self.support,
            self.radius,
            held_out_mm or {},
        )

    def offsets(self, poses: Sequence[JointPose]) -> np.ndarray:
        """The joint offsets (N, 6) the fit gives at the poses."""
        c = self.correction(np.eye(4))
        return np.array([c.offset(p.q_encoder, p.direction) for p in poses])


@dataclass(frozen=True)
class HeldOut:
    """Pose by pose, from the fit that did not see it: the plate centre's error (N, 3), m in the
    camera's frame (each pose's mean corner error), and where the fit put the tool,
    T_camera_tool (N, 4, 4)."""

    errors_m: np.ndarray
    T_camera_tool: np.ndarray

    @property
    def median_mm(self) -> float:
        """The median pose's plate-centre error, mm."""
        return 1e3 * float(np.median(np.linalg.norm(self.errors_m, axis=1)))


@dataclass(frozen=True)
class CorrectionChoice:
    """What the held-out error chose: the fit on every pose with the chosen degree and ridge, the
    held-out error per candidate ((degree, ridge) -> mm, the median pose's plate-centre error),
    and on the same folds: no correction with the base and grip fitted (`uncorrected`), no
    correction with the bench file's base held (`bench`), and the chosen correction."""

    fit: CorrectionFit
    degree: int
    ridge: float
    candidates_mm: dict[tuple[int, float], float]
    uncorrected: HeldOut
    bench: HeldOut
    corrected: HeldOut


def support_radius(q: np.ndarray, scale: np.ndarray) -> float:
    """How far apart poses (N, 6) lie: the median distance from one to its nearest other, in
    units of `scale` (6,); 1 for a single pose. The median, not a wider percentile: in the
    simulator the 90th percentile let the correction reach the handover's grasps, which no plate
    pose was near, and made the jaws' error there worse (docs/calibration.md)."""
    if len(q) < 2:
        return 1.0
    u = q / scale
    d = np.linalg.norm(u[:, None, :] - u[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    return float(max(np.percentile(d.min(axis=1), SUPPORT_PERCENTILE), 1e-6))


def normalisation(poses: Sequence[JointPose]) -> tuple[np.ndarray, np.ndarray]:
    """The features' centre (6,) and scale (6,): the poses' mean and spread per joint."""
    q = np.array([p.q_encoder for p in poses])
    return q.mean(axis=0), np.maximum(q.std(axis=0), _MIN_SCALE)


def _pose_errors(
    pose: JointPose, q: np.ndarray, Z: np.ndarray, X: np.ndarray, kin: PsmKinematics, corners: np.ndarray
) -> np.ndarray:
    return pose.seen.errors_m(Z @ kin.forward(q) @ X, corners).ravel()


def _system(
    poses: Sequence[JointPose],
    Z: np.ndarray,
    X: np.ndarray,
    W: np.ndarray,
    phi: np.ndarray,
    kin: PsmKinematics,
    corners: np.ndarray,
    free: Free,
) -> tuple[np.ndarray, np.ndarray]:
    """The residuals (R,) and their Jacobian (R, P) in (the base's 6 if free, the grip's 6 if
    free, W flattened)."""
    rows_r, rows_J = [], []
    for i, pose in enumerate(poses):
        q = pose.q_encoder + phi[i] @ W
        T = kin.forward(q)
        r = pose.seen.errors_m(Z @ T @ X, corners).ravel()
        blocks = []
        if free.base:
            moved = [pose.seen.errors_m(perturbed(Z, e) @ T @ X, corners).ravel() for e in STEP * np.eye(6)]
            blocks.append((np.column_stack(moved) - r[:, None]) / STEP)
        if free.grip:
            moved = [pose.seen.errors_m(Z @ T @ perturbed(X, e), corners).ravel() for e in STEP * np.eye(6)]
            blocks.append((np.column_stack(moved) - r[:, None]) / STEP)
        if free.weights:
            moved = [_pose_errors(pose, q + e, Z, X, kin, corners) for e in STEP * np.eye(6)]
            Jq = (np.column_stack(moved) - r[:, None]) / STEP
            blocks.append(np.einsum("rj,k->rkj", Jq, phi[i]).reshape(len(r), -1))
        rows_r.append(r)
        rows_J.append(np.hstack(blocks))
    return np.concatenate(rows_r), np.vstack(rows_J)


@dataclass(frozen=True)
class Free:
    """What a fit moves: the base, the grip, the weights."""

    base: bool
    grip: bool
    weights: bool


def _levenberg_marquardt(
    poses: Sequence[JointPose],
    corners: np.ndarray,
    kinematics: PsmKinematics,
    Z: np.ndarray,
    X: np.ndarray,
    W: np.ndarray,
    phi: np.ndarray,
    ridge: float,
    free: Free,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Z, X, W after Levenberg-Marquardt from them on what `free` says, and the residuals."""
    n_pose = 6 * (free.base + free.grip)
    n_w = W.size if free.weights else 0

    def cost(r: np.ndarray, W: np.ndarray) -> float:
        return float(r @ r + ridge * np.sum(W * W))

    def moved(step: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        k = 0
        Z_new, X_new, W_new = Z, X, W
        if free.base:
            Z_new, k = perturbed(Z, step[:6]), 6
        if free.grip:
            X_new, k = perturbed(X, step[k : k + 6]), k + 6
        if free.weights:
            W_new = W + step[k:].reshape(W.shape)
        return Z_new, X_new, W_new

    r, J = _system(poses, Z, X, W, phi, kinematics, corners, free)
    current = cost(r, W)
    damping = DAMPING
    prior = np.r_[np.zeros(n_pose), np.full(n_w, ridge)]
    for _ in range(MAX_ITERATIONS):
        H = J.T @ J + np.diag(prior)
        g = J.T @ r + (np.r_[np.zeros(n_pose), ridge * W.ravel()] if free.weights else 0.0)
        step = -np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-18), g)
        Z_new, X_new, W_new = moved(step)
        r_new, J_new = _system(poses, Z_new, X_new, W_new, phi, kinematics, corners, free)
        trial = cost(r_new, W_new)
        if trial < current:
            done = (current - trial) < CONVERGED * current
            Z, X, W, r, J, current, damping = Z_new, X_new, W_new, r_new, J_new, trial, damping / 3
            if done:
                break
        else:
            damping *= 10
            if damping > 1e8:
                break
    return Z, X, W, r


def fit_correction(
    poses: Sequence[JointPose],
    corners_target_m: np.ndarray,
    kinematics: PsmKinematics,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
    degree: int,
    ridge: float,
    fit_base: bool = True,
    normalise: tuple[np.ndarray, np.ndarray] | None = None,
    fit_grip: bool = True,
) -> CorrectionFit:
    """With `ridge` below `NO_CORRECTION_RIDGE`: the base (unless `fit_base` is False: held at
    the guess) and a correction of `degree` with ridge `ridge`, the plate's grip held at
    `T_tool_target_guess` (its holder's nominal grip, `core.calibration_target`). Held because
    the plate cannot tell a joint offset that is about the same over its poses (the mean of an
    even term) from a plate gripped elsewhere: with the grip free too, the grip wandered
    centimetres in the simulator and took the tool with it, the plate's own error falling while
    the jaws' grew. Otherwise no correction: the base, and the grip unless `fit_grip` is False
    (the hand-eye fit, or the base alone with the grip held).
    `normalise` (centre, scale) defaults to the poses'. CalibrationError with fewer than two
    poses."""
    if len(poses) < 2:
        raise CalibrationError(f"a correction fit needs poses; got {len(poses)}")
    corners = np.asarray(corners_target_m, float)
    centre, scale = normalise if normalise is not None else normalisation(poses)
    q = np.array([p.q_encoder for p in poses])
    d = np.array([p.direction for p in poses])
    phi = ArmCorrection.features(degree, centre, scale, q, d)
    W = np.zeros((feature_count(degree), 6))
    Z, X = np.asarray(T_camera_base_guess, float), np.asarray(T_tool_target_guess, float)
    if ridge >= NO_CORRECTION_RIDGE:
        if fit_base or fit_grip:
            Z, X, _, r = _levenberg_marquardt(
                poses, corners, kinematics, Z, X, W, phi, ridge, Free(fit_base, fit_grip, False)
            )
    else:
        # The base first with the grip held, then the weights with both held.
        if fit_base:
            Z, X, _, r = _levenberg_marquardt(
                poses, corners, kinematics, Z, X, W, phi, ridge, Free(True, False, False)
            )
        Z, X, W, r = _levenberg_marquardt(
            poses, corners, kinematics, Z, X, W, phi, ridge, Free(False, False, True)
        )
    rms = float(np.sqrt(np.mean(r**2)))
    return CorrectionFit(Z, X, degree, centre, scale, W, q, support_radius(q, scale), rms)


def held_out_errors(
    fit: CorrectionFit, poses: Sequence[JointPose], corners_target_m: np.ndarray, kinematics: PsmKinematics
) -> tuple[np.ndarray, np.ndarray]:
    """Under `fit`, each pose's mean corner error (N, 3), m in the camera's frame (where the
    corrected kinematics put the plate's centre against where the camera saw it), and where they
    put the tool, T_camera_tool (N, 4, 4)."""
    corners = np.asarray(corners_target_m, float)
    offsets = fit.offsets(poses)
    errors, tools = [], []
    for pose, dq in zip(poses, offsets, strict=True):
        T_camera_tool = fit.T_camera_base @ kinematics.forward(pose.q_encoder + dq)
        errors.append(pose.seen.errors_m(T_camera_tool @ fit.T_tool_target, corners).mean(axis=0))
        tools.append(T_camera_tool)
    return np.array(errors), np.array(tools)


def _folds(n: int, k: int, seed: int) -> list[np.ndarray]:
    order = np.random.default_rng(seed).permutation(n)
    return [order[i::k] for i in range(k)]


def held_out(
    poses: Sequence[JointPose],
    corners_target_m: np.ndarray,
    kinematics: PsmKinematics,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
    degree: int,
    ridge: float,
    fit_base: bool,
    folds: Sequence[np.ndarray],
    fit_grip: bool = True,
) -> HeldOut:
    """Each pose as the fit (`fit_correction`) without its fold sees it; the features'
    normalisation is every pose's, so each fold's fit is the same model."""
    n = len(poses)
    normalise = normalisation(poses)
    errors, tools = np.zeros((n, 3)), np.zeros((n, 4, 4))
    for fold in folds:
        held = set(fold.tolist())
        train = [poses[i] for i in range(n) if i not in held]
        fit = fit_correction(
            train,
            corners_target_m,
            kinematics,
            T_camera_base_guess,
            T_tool_target_guess,
            degree,
            ridge,
            fit_base,
            normalise,
            fit_grip,
        )
        errors[fold], tools[fold] = held_out_errors(
            fit, [poses[i] for i in fold], corners_target_m, kinematics
        )
    return HeldOut(errors, tools)


def folds_of(n: int, folds: int, seed: int) -> list[np.ndarray]:
    """`folds` folds of n poses (leave-one-out where there are fewer poses than folds); at least
    two poses, or CalibrationError."""
    if n < 2:
        raise CalibrationError(f"{n} poses for a held-out error; at least 2 needed")
    return _folds(n, min(folds, n), seed)


def registration_held_out(
    poses: Sequence[JointPose],
    corners_target_m: np.ndarray,
    kinematics: PsmKinematics,
    T_camera_base_bench: np.ndarray,
    T_tool_target_guess: np.ndarray,
    folds: int,
    seed: int,
) -> tuple[HeldOut, HeldOut]:
    """The registration's own held-out error with no correction, each pose seen by the fit
    without its fold: the base refitted with the plate's grip held at `T_tool_target_guess` (its
    holder's nominal: what the new bench file holds; a grip fitted too can put the plate right
    where the jaws are not), and the bench file's base held with the grip fitted to it (what
    the bench file says, at its best)."""
    split = folds_of(len(poses), folds, seed)
    args = (
        poses,
        corners_target_m,
        kinematics,
        T_camera_base_bench,
        T_tool_target_guess,
        0,
        NO_CORRECTION_RIDGE,
    )
    return held_out(*args, True, split, fit_grip=False), held_out(*args, False, split)


def registration_fit(
    poses: Sequence[JointPose],
    corners_target_m: np.ndarray,
    kinematics: PsmKinematics,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
) -> np.ndarray:
    """The arm's base in the camera (4, 4) fitted to every pose with the plate's grip held at its
    holder's nominal: what the new bench file holds (`registration_held_out`'s refitted base)."""
    fit = fit_correction(
        poses,
        corners_target_m,
        kinematics,
        T_camera_base_guess,
        T_tool_target_guess,
        0,
        NO_CORRECTION_RIDGE,
        True,
        None,
        False,
    )
    return fit.T_camera_base


def choose_correction(
    poses: Sequence[JointPose],
    corners_target_m: np.ndarray,
    kinematics: PsmKinematics,
    T_camera_base_guess: np.ndarray,
    T_tool_target_guess: np.ndarray,
    cfg: CorrectionFitConfig,
    fit_base: bool = True,
) -> CorrectionChoice:
    """The degree and ridge with the smallest held-out error (the median pose's plate-centre error
    over `cfg.correction_folds` folds), fitted again on every pose; beside it, on the same folds, the
    plate-centre errors with no correction (`registration_held_out`, the guessed base the bench
    file's). CalibrationError when there are too few poses for the folds."""
    n = len(poses)
    if n < 2 * cfg.correction_folds:
        raise CalibrationError(
            f"{n} poses for {cfg.correction_folds} folds; at least {2 * cfg.correction_folds} needed"
        )
    split = folds_of(n, cfg.correction_folds, cfg.correction_seed)
    args = (poses, corners_target_m, kinematics, T_camera_base_guess, T_tool_target_guess)
    uncorrected, bench = registration_held_out(*args, cfg.correction_folds, cfg.correction_seed)
    candidates: dict[tuple[int, float], float] = {}
    best: tuple[int, float] | None = None
    best_errors = uncorrected
    for degree in cfg.correction_degrees:
        for ridge in cfg.correction_ridges:
            errors = held_out(*args, degree, ridge, fit_base, split)
            candidates[(degree, ridge)] = errors.median_mm
            if best is None or candidates[(degree, ridge)] < candidates[best]:
                best, best_errors = (degree, ridge), errors
    assert best is not None
    fit = fit_correction(*args, best[0], best[1], fit_base, normalisation(poses))
    return CorrectionChoice(fit, best[0], best[1], candidates, uncorrected, bench, best_errors)
