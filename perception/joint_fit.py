"""The joint correction's fit: where the arm's joints really are, learned from the calibration
plate's corners, with the arm's base and the plate's grip (`houston.core.joint_correction`).

The same problem as the hand-eye fit (`perception.hand_eye`), with the encoders' forward
kinematics replaced by the corrected ones:

    p_ij = T_camera_base @ FK(q_i + W.T @ features(q_i, d_i)) @ T_tool_target @ c_j

over every corner `j` of every pose `i` (encoder joints `q_i`, last-move directions `d_i`).
Levenberg-Marquardt on the base and the grip (twelve parameters, or six with the base held where
the bench file says) and the weights `W`, with a ridge on `W`; the Jacobian in `W` is the
kinematics' own (finite differences in the joints) times the features. Which degree and ridge
is chosen by held-out error: k folds of poses, each fitted without its fold and scored on it
(`choose_correction`), against the same folds with no correction at all; the fit's residual
itself never decides.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from houston.core.errors import CalibrationError, ConfigError
from houston.core.joint_correction import MAX_DEGREE, ArmCorrection, monomial_powers
from houston.core.psm import PsmKinematics
from houston.perception.hand_eye import PoseObservation

__all__ = [
    "CorrectionChoice",
    "CorrectionFit",
    "CorrectionFitConfig",
    "JointPose",
    "choose_correction",
    "fit_correction",
    "held_out_errors",
    "normalisation",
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

    degrees: tuple[int, ...] = (1, 2, 3)
    """polynomial degrees of the joint offset to try, each in 0..4"""
    ridges: tuple[float, ...] = (1e-5, 1e-4, 1e-3)
    """ridge weights on the offset's weights to try, m^2 per rad^2 (m^2 per m for insertion), each > 0"""
    folds: int = 5
    """folds of poses for the held-out error, 3..20"""
    seed: int = 0
    """seed of the folds' shuffle, an integer >= 0"""

    def __post_init__(self) -> None:
        if not self.degrees or any(not 0 <= d <= MAX_DEGREE for d in self.degrees):
            raise ConfigError(f"correction degrees must each be within 0..{MAX_DEGREE}, got {self.degrees}")
        if not self.ridges or any(not r > 0 for r in self.ridges):
            raise ConfigError(f"correction ridges must each be positive, got {self.ridges}")
        if not 3 <= self.folds <= 20:
            raise ConfigError(f"correction folds must be within 3..20, got {self.folds}")
        if self.seed < 0:
            raise ConfigError("correction seed must be >= 0")


@dataclass(frozen=True)
class CorrectionFit:
    """A fit: the base in the camera (4, 4), the plate in the jaws (4, 4), the correction's
    degree, normalisation (6,), (6,) and weights (F, 6), and the RMS corner residual (m)."""

    T_camera_base: np.ndarray
    T_tool_target: np.ndarray
    degree: int
    centre: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    rms_m: float

    def offsets(self, poses: Sequence[JointPose]) -> np.ndarray:
        """The joint offsets (N, 6) the fit gives at the poses."""
        q = np.array([p.q_encoder for p in poses])
        d = np.array([p.direction for p in poses])
        return ArmCorrection.features(self.degree, self.centre, self.scale, q, d) @ self.weights

    def correction(self, T_world_camera: np.ndarray, held_out_mm: dict[str, float]) -> ArmCorrection:
        """The correction as its file holds it, the base put in the world by the camera's pose."""
        return ArmCorrection(
            self.degree,
            self.centre,
            self.scale,
            self.weights,
            T_world_camera @ self.T_camera_base,
            held_out_mm,
        )


@dataclass(frozen=True)
class CorrectionChoice:
    """What the held-out error chose: the fit on every pose with the chosen degree and ridge, the
    held-out errors per candidate ((degree, ridge) -> mm, the median pose's RMS corner error),
    and, pose by pose on the same folds, the corner errors with no correction (the base and grip
    fitted, or held at the bench file's base) and with the chosen one (m, (N, 3): each pose's
    mean corner error, the plate's centre, in the camera's frame)."""

    fit: CorrectionFit
    degree: int
    ridge: float
    candidates_mm: dict[tuple[int, float], float]
    uncorrected_m: np.ndarray
    bench_m: np.ndarray
    corrected_m: np.ndarray


def normalisation(poses: Sequence[JointPose]) -> tuple[np.ndarray, np.ndarray]:
    """The features' centre (6,) and scale (6,): the poses' mean and spread per joint."""
    q = np.array([p.q_encoder for p in poses])
    return q.mean(axis=0), np.maximum(q.std(axis=0), _MIN_SCALE)


def _perturbed(T: np.ndarray, delta: np.ndarray) -> np.ndarray:
    from houston.core.transforms import make_T, so3_exp

    return make_T(so3_exp(delta[3:]) @ T[:3, :3], T[:3, 3] + delta[:3])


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
    fit_base: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """The residuals (R,) and their Jacobian (R, P) in (base 6 if fitted, grip 6, W flattened)."""
    rows_r, rows_J = [], []
    for i, pose in enumerate(poses):
        q = pose.q_encoder + phi[i] @ W
        T = kin.forward(q)
        r = pose.seen.errors_m(Z @ T @ X, corners).ravel()
        blocks = []
        if fit_base:
            blocks.append(
                np.column_stack(
                    [
                        (pose.seen.errors_m(_perturbed(Z, e) @ T @ X, corners).ravel() - r) / STEP
                        for e in STEP * np.eye(6)
                    ]
                )
            )
        blocks.append(
            np.column_stack(
                [
                    (pose.seen.errors_m(Z @ T @ _perturbed(X, e), corners).ravel() - r) / STEP
                    for e in STEP * np.eye(6)
                ]
            )
        )
        Jq = np.column_stack(
            [(_pose_errors(pose, q + e, Z, X, kin, corners) - r) / STEP for e in STEP * np.eye(6)]
        )
        blocks.append(np.einsum("rj,k->rkj", Jq, phi[i]).reshape(len(r), -1))
        rows_r.append(r)
        rows_J.append(np.hstack(blocks))
    return np.concatenate(rows_r), np.vstack(rows_J)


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
) -> CorrectionFit:
    """Fit the base (unless `fit_base` is False: held at the guess), the grip and a correction of
    `degree` with ridge `ridge` to the poses; `normalise` (centre, scale) defaults to the poses'.
    CalibrationError when there are fewer poses than a pose's six numbers can pin down."""
    if len(poses) < 2:
        raise CalibrationError(f"a correction fit needs poses; got {len(poses)}")
    corners = np.asarray(corners_target_m, float)
    centre, scale = normalise if normalise is not None else normalisation(poses)
    features = len(monomial_powers(degree)) + 6
    q = np.array([p.q_encoder for p in poses])
    d = np.array([p.direction for p in poses])
    phi = ArmCorrection.features(degree, centre, scale, q, d)
    Z, X = np.asarray(T_camera_base_guess, float), np.asarray(T_tool_target_guess, float)
    W = np.zeros((features, 6))
    pose_params = 12 if fit_base else 6

    def cost(r: np.ndarray, W: np.ndarray) -> float:
        return float(r @ r + ridge * np.sum(W * W))

    r, J = _system(poses, Z, X, W, phi, kinematics, corners, fit_base)
    current = cost(r, W)
    damping = DAMPING
    prior = np.r_[np.zeros(pose_params), np.full(W.size, ridge)]
    for _ in range(MAX_ITERATIONS):
        H = J.T @ J + np.diag(prior)
        g = J.T @ r + np.r_[np.zeros(pose_params), ridge * W.ravel()]
        step = -np.linalg.solve(H + damping * np.diag(np.diag(H) + 1e-18), g)
        Z_new = _perturbed(Z, step[:6]) if fit_base else Z
        X_new = _perturbed(X, step[pose_params - 6 : pose_params])
        W_new = W + step[pose_params:].reshape(W.shape)
        r_new, J_new = _system(poses, Z_new, X_new, W_new, phi, kinematics, corners, fit_base)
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
    rms = (
        float(np.sqrt(np.mean(r.reshape(-1, 3) ** 2) * 3))
        if r.size % 3 == 0
        else float(np.sqrt(np.mean(r**2)))
    )
    return CorrectionFit(Z, X, degree, centre, scale, W, rms)


def held_out_errors(
    fit: CorrectionFit, poses: Sequence[JointPose], corners_target_m: np.ndarray, kinematics: PsmKinematics
) -> np.ndarray:
    """Each pose's mean corner error (N, 3), m in the camera's frame, under `fit`: where the
    corrected kinematics put the plate's centre against where the camera saw it."""
    corners = np.asarray(corners_target_m, float)
    offsets = fit.offsets(poses)
    out = []
    for pose, dq in zip(poses, offsets, strict=True):
        T = fit.T_camera_base @ kinematics.forward(pose.q_encoder + dq) @ fit.T_tool_target
        out.append(pose.seen.errors_m(T, corners).mean(axis=0))
    return np.array(out)


def _folds(n: int, k: int, seed: int) -> list[np.ndarray]:
    order = np.random.default_rng(seed).permutation(n)
    return [order[i::k] for i in range(k)]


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
    over `cfg.folds` folds), fitted again on every pose; beside it, on the same folds, the
    plate-centre errors with no correction and with the guessed base held (the bench file's).
    CalibrationError when there are too few poses for the folds."""
    n = len(poses)
    if n < 2 * cfg.folds:
        raise CalibrationError(f"{n} poses for {cfg.folds} folds; at least {2 * cfg.folds} needed")
    normalise = normalisation(poses)
    folds = _folds(n, cfg.folds, cfg.seed)

    def held_out(degree: int, ridge: float, base: bool) -> np.ndarray:
        errors = np.zeros((n, 3))
        for held in folds:
            train = [poses[i] for i in sorted(set(range(n)) - set(held.tolist()))]
            fit = fit_correction(
                train,
                corners_target_m,
                kinematics,
                T_camera_base_guess,
                T_tool_target_guess,
                degree,
                ridge,
                base,
                normalise,
            )
            errors[held] = held_out_errors(fit, [poses[i] for i in held], corners_target_m, kinematics)
        return errors

    uncorrected = held_out(0, NO_CORRECTION_RIDGE, True)
    bench = held_out(0, NO_CORRECTION_RIDGE, False)
    candidates: dict[tuple[int, float], float] = {}
    best: tuple[int, float] | None = None
    best_errors = uncorrected
    for degree in cfg.degrees:
        for ridge in cfg.ridges:
            errors = held_out(degree, ridge, fit_base)
            candidates[(degree, ridge)] = 1e3 * float(np.median(np.linalg.norm(errors, axis=1)))
            if best is None or candidates[(degree, ridge)] < candidates[best]:
                best, best_errors = (degree, ridge), errors
    assert best is not None
    fit = fit_correction(
        poses,
        corners_target_m,
        kinematics,
        T_camera_base_guess,
        T_tool_target_guess,
        best[0],
        best[1],
        fit_base,
        normalise,
    )
    return CorrectionChoice(fit, best[0], best[1], candidates, uncorrected, bench, best_errors)
