"""Where an arm's joints really are, given what its encoders say: a correction of the cable-driven
error learned at calibration (`houston calibrate --correction`), and its file.

A cable-driven arm's joints sit away from their encoders by an offset that is smooth over the
configuration (cable stretch and coupling) plus a backlash that depends on the direction each
joint last moved. The correction models both, per joint:

    q_true ~ q_encoder + trust(q_encoder) * W.T @ features(q_encoder, direction)

`features` are the monomials of the normalised joints `(q - centre) / scale` of degree 1 up to
`degree`, followed by the six directions (-1, 0 or +1: the sign of each joint's last move, 0
where unknown), so the backlash's half-band is the direction's weight. There is no constant: a
joint offset the same everywhere is, to the cameras, the base's (a turned base) or the plate's
grip, and the bench file's base carries it. `trust` is 1 near the calibration's poses and
falls to 0 away from them: a polynomial is not trusted where no pose was. Radians, and metres
for the insertion joint, as the encoders.

The file (JSON, `FORMAT` 1) a lab can load and write by hand::

    {"format": 1, "kind": "houston-joint-correction",
     "arms": {"PSM1": {"degree": 2, "centre": [6], "scale": [6], "weights": [[6] x F],
                       "T_world_base": [[4] x 4], "support": [[6] x N], "radius": R,
                       "held_out_mm": {...}}, ...}}

`weights` holds one row per feature (the monomials in `monomial_powers(degree)` order less
the first, the constant; then the six directions) and one column per joint; `T_world_base` is
the arm's base the correction was fitted with (a correction and its base belong together: what
the offset cannot tell from a turned base went into the base); `support` holds the encoder
joints of the poses it was fitted on and `radius` how far apart they lie (the median distance
from one to its nearest other, in units of `scale`); `held_out_mm` is what the fit measured on
poses it did not see.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from houston.core.errors import CommandRejected, ConfigError

__all__ = [
    "FORMAT",
    "MAX_DEGREE",
    "ArmCorrection",
    "JointCorrections",
    "correction_path_beside",
    "feature_count",
    "monomial_powers",
    "shipped_correction_path",
]

FORMAT = 1
KIND = "houston-joint-correction"
SHIPPED_FILE = "bench.correction.json"
MAX_DEGREE = 4
# Newton iterations turning wanted (true) joints into encoder commands, their stop (rad, m) and
# the finite-difference step of the offset's slope.
_INVERSE_ITERATIONS = 20
_INVERSE_TOLERANCE = 1e-12
_SLOPE_STEP = 1e-7


@cache
def monomial_powers(degree: int) -> np.ndarray:
    """Exponents (F, 6) of every monomial of six variables of total degree <= `degree`, the
    constant first, then by degree."""
    rows = [
        np.bincount(np.array(combo, dtype=int), minlength=6)
        for d in range(degree + 1)
        for combo in itertools.combinations_with_replacement(range(6), d)
    ]
    return np.array(rows, dtype=int)


def feature_count(degree: int) -> int:
    """The features of a correction of `degree`: its monomials less the constant, and the six
    directions."""
    return len(monomial_powers(degree)) - 1 + 6


def _array(name: str, value: Any, shape: tuple[int, ...]) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape or not np.all(np.isfinite(arr)):
        raise ConfigError(f"joint correction: {name} must be {shape} finite numbers, got shape {arr.shape}")
    return arr


@dataclass(frozen=True)
class ArmCorrection:
    """One arm's correction: polynomial `degree` (0..MAX_DEGREE), the normalisation `centre` (6,)
    and `scale` (6,) (rad; m for insertion), `weights` (F, 6) (rad; m), the base it was fitted
    with `T_world_base` (4, 4), the encoder joints of its poses `support` (N, 6) (rad; m) and
    their spacing `radius` (units of `scale`), and the held-out error the fit measured (mm)."""

    degree: int
    centre: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    T_world_base: np.ndarray
    support: np.ndarray
    radius: float
    held_out_mm: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not 0 <= self.degree <= MAX_DEGREE:
            raise ConfigError(f"joint correction: degree must be within 0..{MAX_DEGREE}, got {self.degree}")
        object.__setattr__(self, "centre", _array("centre", self.centre, (6,)))
        scale = _array("scale", self.scale, (6,))
        if np.any(scale <= 0):
            raise ConfigError("joint correction: scale must be positive")
        object.__setattr__(self, "scale", scale)
        rows = feature_count(self.degree)
        object.__setattr__(self, "weights", _array("weights", self.weights, (rows, 6)))
        object.__setattr__(self, "T_world_base", _array("T_world_base", self.T_world_base, (4, 4)))
        support = np.asarray(self.support, dtype=float)
        if (
            support.ndim != 2
            or support.shape[1:] != (6,)
            or len(support) == 0
            or not np.all(np.isfinite(support))
        ):
            raise ConfigError("joint correction: support must be one or more rows of 6 finite numbers")
        object.__setattr__(self, "support", support)
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise ConfigError(f"joint correction: radius must be positive, got {self.radius}")

    @staticmethod
    def features(
        degree: int, centre: np.ndarray, scale: np.ndarray, q: np.ndarray, direction: np.ndarray
    ) -> np.ndarray:
        """The features (N, F) of joints q (N, 6) with last-move directions (N, 6)."""
        u = (np.atleast_2d(q) - centre) / scale
        powers = monomial_powers(degree)[1:]
        monomials = np.prod(u[:, None, :] ** powers[None, :, :], axis=2)
        return np.hstack([monomials, np.atleast_2d(direction)])

    def offset(self, q_encoder: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Where the joints are less where the encoders say (6,) at encoder joints (6,) after moves
        in `direction` (6,: -1, 0, +1 per joint)."""
        phi = self.features(self.degree, self.centre, self.scale, q_encoder, direction)
        return self.trust(q_encoder) * (phi @ self.weights)[0]

    def trust(self, q_encoder: np.ndarray) -> float:
        """How much of the offset applies at encoder joints (6,): 1 within `radius` of a pose the
        fit saw (in units of `scale`), falling linearly to 0 at twice that, so the correction never
        extrapolates its polynomial to configurations no pose was near."""
        q = np.asarray(q_encoder, dtype=float)
        nearest = float(np.min(np.linalg.norm((self.support - q) / self.scale, axis=1)))
        return float(np.clip(2.0 - nearest / self.radius, 0.0, 1.0))

    def true_joints(self, q_encoder: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The joints (6,) where the correction puts them, from the encoders' (6,)."""
        q = np.asarray(q_encoder, dtype=float)
        return q + self.offset(q, direction)

    def encoder_for(self, q_true: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """The encoder joints (6,) that put the joints at `q_true` (6,) after moves in `direction`;
        CommandRejected where Newton's iterations do not converge (a correction far outside the
        poses it was fitted on)."""
        q_true = np.asarray(q_true, dtype=float)
        q = q_true - self.offset(q_true, direction)
        for _ in range(_INVERSE_ITERATIONS):
            here = self.offset(q, direction)
            miss = q + here - q_true
            if np.max(np.abs(miss)) < _INVERSE_TOLERANCE:
                break
            slope = np.column_stack(
                [(self.offset(q + e, direction) - here) / _SLOPE_STEP for e in _SLOPE_STEP * np.eye(6)]
            )
            q = q - np.linalg.solve(np.eye(6) + slope, miss)
        else:
            raise CommandRejected(
                "the joint correction cannot reach these joints (its inverse did not converge)"
            )
        return q

    def to_json(self) -> dict[str, Any]:
        return {
            "degree": self.degree,
            "centre": self.centre.tolist(),
            "scale": self.scale.tolist(),
            "weights": self.weights.tolist(),
            "T_world_base": self.T_world_base.tolist(),
            "support": self.support.tolist(),
            "radius": float(self.radius),
            "held_out_mm": {k: float(v) for k, v in self.held_out_mm.items()},
        }

    @staticmethod
    def from_json(data: Mapping[str, Any]) -> ArmCorrection:
        try:
            return ArmCorrection(
                int(data["degree"]),
                np.asarray(data["centre"], dtype=float),
                np.asarray(data["scale"], dtype=float),
                np.asarray(data["weights"], dtype=float),
                np.asarray(data["T_world_base"], dtype=float),
                np.asarray(data["support"], dtype=float),
                float(data["radius"]),
                {str(k): float(v) for k, v in dict(data.get("held_out_mm", {})).items()},
            )
        except (KeyError, TypeError, ValueError) as err:
            raise ConfigError(f"joint correction: an arm's entry is malformed ({err})") from None


@dataclass(frozen=True)
class JointCorrections:
    """Each arm's correction by name (`PSM1`, `PSM2`): what a correction file holds."""

    arms: Mapping[str, ArmCorrection]

    def to_text(self) -> str:
        body = {"format": FORMAT, "kind": KIND, "arms": {k: v.to_json() for k, v in self.arms.items()}}
        return json.dumps(body, indent=1) + "\n"

    @staticmethod
    def from_text(text: str, source: str = "joint correction") -> JointCorrections:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise ConfigError(f"{source}: not JSON ({err.msg}, line {err.lineno})") from None
        if not isinstance(data, dict) or data.get("kind") != KIND or data.get("format") != FORMAT:
            raise ConfigError(f"{source}: not a joint correction of format {FORMAT} (kind {KIND!r})")
        arms = data.get("arms")
        if not isinstance(arms, dict) or not arms:
            raise ConfigError(f"{source}: no arms")
        return JointCorrections({str(k): ArmCorrection.from_json(v) for k, v in arms.items()})

    @staticmethod
    def load(path: Path) -> JointCorrections:
        """The corrections in file `path`; ConfigError (one line) if it is missing or malformed."""
        if not Path(path).is_file():
            raise ConfigError(f"joint correction {path} does not exist")
        return JointCorrections.from_text(Path(path).read_text(), str(path))


def shipped_correction_path() -> Path:
    """The shipped correction: the one `houston calibrate --correction` fitted on the shipped
    simulator's arms, beside the shipped bench file (`core/bench.correction.json`)."""
    return Path(str(resources.files("houston.core").joinpath(SHIPPED_FILE)))


def correction_path_beside(bench_path: Path) -> Path:
    """Where `houston calibrate` writes the correction for bench file `bench_path`: beside it,
    `NAME.correction.json`."""
    bench_path = Path(bench_path)
    return bench_path.with_name(bench_path.stem + ".correction.json")
