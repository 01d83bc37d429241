"""Phase 2: the learned grasp correction, π_x then π_y, with the paper's step decay.

π_x runs to convergence, then π_y. Each axis steps the receiver by the current step along its
world axis in the direction the ensemble votes; the step is multiplied by β = 0.5 whenever the
vote flips, and the axis is done once the step falls below 0.2 mm. Then the handover descends
1 cm and closes the jaws.

Two guards keep an unsure policy from walking the jaws off a good position: a vote on which the
ensemble's members do not agree (fewer than `min_agreement` of them) moves nothing and counts
as a flip, since members part ways where the answer is close (the default, 0.6, is a plain
majority of five: demanding all five stalled corrections that the majority had right; the
measurement is in docs/calibration.md); and an axis that runs nearly
along the wire (within asin(`min_across_wire`) of the direction the jaws were aimed along,
which is the wire's as perception saw it) is skipped: moving along the wire cannot bring the
jaws over it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Protocol

import numpy as np

from houston.control.crops import AXES, CROPS, ego_crop
from houston.control.demos import axis_vector, translate
from houston.control.grasp_net import load_policy
from houston.core.bench import ARM_NAMES
from houston.core.errors import ConfigError
from houston.core.interfaces import Arm, Camera

__all__ = [
    "GraspPolicyConfig",
    "LearnedCorrection",
    "SharedCorrection",
    "across_wire",
    "agreed_direction",
    "decayed_steps",
]


class Policy(Protocol):
    """Each member's vote, (members,) of +1/-1, on the direction along one axis from one crop."""

    def votes(self, crop: np.ndarray) -> np.ndarray: ...


class SharedPolicy(Protocol):
    """Each member's votes on both directions, (members, 2) of +1/-1, from the x and the y crop."""

    def votes(self, *crops: np.ndarray) -> np.ndarray: ...


def agreed_direction(votes: np.ndarray, min_agreement: float) -> int:
    """+1 or -1 if at least `min_agreement` (> 0.5) of the (members,) votes say so, else 0
    (unsure)."""
    plus = float(np.mean(np.asarray(votes) > 0))
    if plus >= min_agreement:
        return 1
    if 1.0 - plus >= min_agreement:
        return -1
    return 0


def across_wire(axis: str, wire_direction: np.ndarray) -> float:
    """How much of a step along a world axis goes across a wire of that direction (world, (3,)),
    in the horizontal plane: 1 across it, 0 along it."""
    t = np.array([wire_direction[0], wire_direction[1], 0.0])
    norm = float(np.linalg.norm(t))
    if norm < 1e-9:
        return 1.0
    return float(np.sqrt(max(0.0, 1.0 - float(axis_vector(axis) @ (t / norm)) ** 2)))


@dataclass(frozen=True)
class GraspPolicyConfig:
    """Initial step (m), decay β, stop threshold (m), iteration cap per axis, the largest total
    correction per axis (m: more than the arm's positioning error can explain means the policy is
    wrong, so the axis stops there), the fraction of ensemble members that must agree for a step,
    the least part of an axis that must run across the wire for the axis to be corrected at
    all, and the axes corrected again at the grasp height after the descent (`refine_axes`, x
    and/or y, none: the paper's) from a first step of `refine_initial_step_m` (m).
    The crops centre on the tool model's grip depth (`houston.core.tool.LND_JAW`), as in the
    demonstrations."""

    initial_step_m: float = 0.002
    beta: float = 0.5
    min_step_m: float = 0.0002
    max_iterations: int = 25
    max_correction_m: float = 0.008
    min_agreement: float = 0.6
    min_across_wire: float = 0.5
    refine_axes: tuple[str, ...] = ("y",)
    refine_initial_step_m: float = 0.001

    def __post_init__(self) -> None:
        if not 0.5 < self.min_agreement <= 1.0:
            raise ConfigError(f"grasp.min_agreement: must be in (0.5, 1], got {self.min_agreement}")
        if not 0.0 <= self.min_across_wire <= 1.0:
            raise ConfigError(f"grasp.min_across_wire: must be in [0, 1], got {self.min_across_wire}")
        if not 0 < self.beta < 1:
            raise ConfigError(f"grasp.beta: must be in (0, 1), got {self.beta}")
        if not 0 < self.min_step_m < self.initial_step_m:
            raise ConfigError("grasp: need 0 < min_step_m < initial_step_m")
        if not set(self.refine_axes) <= {"x", "y"}:
            raise ConfigError(f"grasp.refine_axes: each x or y, got {self.refine_axes!r}")
        if not self.min_step_m < self.refine_initial_step_m <= self.initial_step_m:
            raise ConfigError("grasp: need min_step_m < refine_initial_step_m <= initial_step_m")


class DecayingStep:
    """One axis's step: starts at initial_step_m, multiplied by β whenever the vote flips; the
    axis is done once the step would fall below min_step_m."""

    def __init__(self, cfg: GraspPolicyConfig) -> None:
        self.cfg = cfg
        self.step_m = cfg.initial_step_m
        self.previous: int | None = None
        self.total_m = 0.0
        self.done = False

    def next(self, direction: int) -> float:
        """Signed step (m) to take after a vote (+1, -1, or 0: unsure, which halves the step like
        a flip and moves nothing); 0.0 once done (step below the threshold, or the total
        correction would exceed its bound)."""
        if direction == 0:
            self.step_m *= self.cfg.beta
            self.done = self.done or self.step_m < self.cfg.min_step_m
            return 0.0
        if self.previous is not None and direction != self.previous:
            self.step_m *= self.cfg.beta
        self.previous = direction
        if (
            self.step_m < self.cfg.min_step_m
            or abs(self.total_m + direction * self.step_m) > self.cfg.max_correction_m
        ):
            self.done = True
        if self.done:
            return 0.0
        self.total_m += direction * self.step_m
        return direction * self.step_m


def decayed_steps(directions: list[int], cfg: GraspPolicyConfig) -> list[float]:
    """The step (m) taken after each vote: halved whenever the vote flips (pure rule)."""
    stepper = DecayingStep(cfg)
    return [abs(stepper.next(d)) for d in directions]


class LearnedCorrection:
    """π_x to convergence, then π_y, on ego-centric crops, for one receiving arm at a time."""

    def __init__(
        self,
        policies: Mapping[tuple[str, str], Policy],
        cameras: Mapping[str, Camera],
        config: GraspPolicyConfig | None = None,
        on_step: Callable[[str, int, float], None] | None = None,
    ) -> None:
        self.policies = policies
        self.cameras = cameras
        self.config = config or GraspPolicyConfig()
        self.on_step = on_step

    @staticmethod
    def shipped(
        cameras: Mapping[str, Camera], config: GraspPolicyConfig | None = None, folder: Path | None = None
    ) -> LearnedCorrection:
        """The ensembles for both arms and axes in `folder` (none: the shipped ones)."""
        policies = {(arm, axis): load_policy(folder, arm, axis) for arm in ARM_NAMES for axis in AXES}
        return LearnedCorrection(policies, cameras, config)

    def _crop(self, receiver: Arm, axis: str) -> np.ndarray:
        spec = CROPS[axis]
        return ego_crop(self.cameras[spec.camera], receiver, spec)

    def _axes(self, receiver: Arm) -> list[str]:
        """The axes worth correcting: the jaws' x axis was aimed along the perceived wire."""
        wire = receiver.measured_cp()[:3, 0]
        return [a for a in AXES if across_wire(a, wire) >= self.config.min_across_wire]

    def correct(self, receiver: Arm) -> None:
        self._correct(receiver, self._axes(receiver), self.config)

    def refine(self, receiver: Arm) -> None:
        """At the grasp height, after the descent: the `refine_axes` again, from a step of
        `refine_initial_step_m` (the descent moves the jaws by the arm's own error changing on
        the way down; the overhead view of π_y is the same at either height)."""
        cfg = replace(self.config, initial_step_m=self.config.refine_initial_step_m)
        self._correct(receiver, [a for a in self._axes(receiver) if a in cfg.refine_axes], cfg)

    def _correct(self, receiver: Arm, axes: list[str], cfg: GraspPolicyConfig) -> None:
        for axis in axes:
            policy, stepper = self.policies[(receiver.name, axis)], DecayingStep(cfg)
            for i in range(cfg.max_iterations):
                votes = policy.votes(self._crop(receiver, axis))
                direction = agreed_direction(votes, cfg.min_agreement)
                step = stepper.next(direction)
                if direction == 0 and self.on_step is not None:
                    self.on_step(axis, i, 0.0)  # unsure: the step shrinks and nothing moves
                if stepper.done:
                    break
                if step == 0.0:
                    continue
                if self.on_step is not None:
                    self.on_step(axis, i, step)
                if not translate(receiver, step * axis_vector(axis)):
                    break


class SharedCorrection(LearnedCorrection):
    """The Shared (x,y) baseline: one ensemble sees both crops and steps both axes at once, each
    with its own decaying step, until both are done."""

    def __init__(
        self,
        policies: Mapping[str, SharedPolicy],
        cameras: Mapping[str, Camera],
        config: GraspPolicyConfig | None = None,
        on_step: Callable[[str, int, float], None] | None = None,
    ) -> None:
        super().__init__({}, cameras, config, on_step)
        self.shared = policies

    @staticmethod
    def shipped(
        cameras: Mapping[str, Camera], config: GraspPolicyConfig | None = None, folder: Path | None = None
    ) -> SharedCorrection:
        """The Shared (x,y) ensembles for both arms in `folder` (none: the shipped ones)."""
        return SharedCorrection({arm: load_policy(folder, arm, "xy") for arm in ARM_NAMES}, cameras, config)

    def refine(self, receiver: Arm) -> None:
        """Nothing after the descent: the baseline is the paper's."""
        return None

    def correct(self, receiver: Arm) -> None:
        cfg, policy = self.config, self.shared[receiver.name]
        steppers = {axis: DecayingStep(cfg) for axis in AXES}
        for axis in set(AXES) - set(self._axes(receiver)):
            steppers[axis].done = True
        for i in range(cfg.max_iterations):
            if all(s.done for s in steppers.values()):
                break
            votes = np.asarray(policy.votes(*(self._crop(receiver, axis) for axis in AXES))).reshape(-1, 2)
            delta = np.zeros(3)
            for k, axis in enumerate(AXES):
                if not steppers[axis].done:
                    step = steppers[axis].next(agreed_direction(votes[:, k], cfg.min_agreement))
                    delta += step * axis_vector(axis)
                    if self.on_step is not None and step != 0.0:
                        self.on_step(axis, i, step)
            if np.any(delta) and not translate(receiver, delta):
                break
