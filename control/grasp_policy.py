"""Phase 2: the learned grasp correction, π_x then π_y, with the paper's step decay.

π_x runs to convergence, then π_y. Each axis steps the receiver by the current step along its
world axis in the direction the ensemble votes; the step is multiplied by β = 0.5 whenever the
vote flips, and the axis is done once the step falls below 0.2 mm. Then the handover descends
1 cm and closes the jaws.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from houston.control.crops import AXES, CROPS, ego_crop
from houston.control.demos import axis_vector, translate
from houston.control.errors import ConfigError
from houston.control.grasp_net import load_shipped
from houston.control.interfaces import Arm, Camera

ARMS = ("PSM1", "PSM2")


class Policy(Protocol):
    """Votes the direction (+1/-1) along one axis from one crop."""

    def direction(self, crop: np.ndarray) -> int: ...


class SharedPolicy(Protocol):
    """Votes both directions, (2,) of +1/-1, from the x and the y crop."""

    def directions(self, *crops: np.ndarray) -> np.ndarray: ...


@dataclass(frozen=True)
class GraspPolicyConfig:
    """Initial step (m), decay β, stop threshold (m), iteration cap per axis, grip depth (m), and
    the largest total correction per axis (m): more than the arm's positioning error can explain
    means the policy is wrong, so the axis stops there."""

    initial_step_m: float = 0.002
    beta: float = 0.5
    min_step_m: float = 0.0002
    max_iterations: int = 25
    grip_depth_m: float = 0.006
    max_correction_m: float = 0.008

    def __post_init__(self) -> None:
        if not 0 < self.beta < 1:
            raise ConfigError(f"grasp.beta: must be in (0, 1), got {self.beta}")
        if not 0 < self.min_step_m < self.initial_step_m:
            raise ConfigError("grasp: need 0 < min_step_m < initial_step_m")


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
        """Signed step (m) to take after a vote; 0.0 once done (step below the threshold, or the
        total correction would exceed its bound)."""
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
    def shipped(cameras: Mapping[str, Camera], config: GraspPolicyConfig | None = None) -> LearnedCorrection:
        """The shipped ensembles for both arms and axes."""
        policies = {(arm, axis): load_shipped(arm, axis) for arm in ARMS for axis in AXES}
        return LearnedCorrection(policies, cameras, config)

    def _crop(self, receiver: Arm, axis: str) -> np.ndarray:
        spec = CROPS[axis]
        return ego_crop(self.cameras[spec.camera], receiver, spec, self.config.grip_depth_m)

    def correct(self, receiver: Arm) -> None:
        for axis in AXES:
            policy, stepper = self.policies[(receiver.name, axis)], DecayingStep(self.config)
            for i in range(self.config.max_iterations):
                step = stepper.next(policy.direction(self._crop(receiver, axis)))
                if stepper.done:
                    break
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
    def shipped(cameras: Mapping[str, Camera], config: GraspPolicyConfig | None = None) -> SharedCorrection:
        """The shipped Shared (x,y) ensembles for both arms."""
        return SharedCorrection({arm: load_shipped(arm, "xy") for arm in ARMS}, cameras, config)

    def correct(self, receiver: Arm) -> None:
        policy = self.shared[receiver.name]
        steppers = {axis: DecayingStep(self.config) for axis in AXES}
        for i in range(self.config.max_iterations):
            votes = policy.directions(*(self._crop(receiver, axis) for axis in AXES))
            delta = np.zeros(3)
            for axis, vote in zip(AXES, votes, strict=True):
                if not steppers[axis].done:
                    step = steppers[axis].next(int(vote))
                    delta += step * axis_vector(axis)
                    if self.on_step is not None and not steppers[axis].done:
                        self.on_step(axis, i, step)
            if all(s.done for s in steppers.values()) or not translate(receiver, delta):
                break
