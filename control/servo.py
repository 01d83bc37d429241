"""Algorithm 1 of the paper: a fixed-point visual servo, reusable for any estimate and target.

Each iteration estimates the state, computes the update toward the target with the distance
metric, applies it to the arm, and stops once the update is below the tolerance or after
`max_iterations`. The pieces are plain callables, so the same loop serves presentation toward
the camera and handover positioning.

An update can take the state out of sight (a needle turned edge-on, or behind the gripper).
Given a way to scale updates, the servo then backs off: it undoes `backoff` of the last
update it applied and looks again, and keeps halving back toward the last pose where the state
was seen until it is seen again; out of iterations with the state lost, it goes all the way
back there, so the next step starts from a view.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from houston.core.errors import ConfigError

__all__ = ["FixedPointServo", "ServoConfig", "ServoResult", "ServoStep"]

State = TypeVar("State")
Update = TypeVar("Update")


@dataclass(frozen=True)
class ServoConfig:
    """N_max iterations, the tolerance on the update size (same unit as `size`), and the
    fraction of the last applied update undone when the state is lost after it."""

    max_iterations: int = 8
    tolerance: float = 0.03
    backoff: float = 0.5

    def __post_init__(self) -> None:
        if not 0 < self.backoff <= 1:
            raise ConfigError(f"servo.backoff: must be in (0, 1], got {self.backoff}")
        if self.max_iterations < 1:
            raise ConfigError(f"servo.max_iterations: must be >= 1, got {self.max_iterations}")
        if not self.tolerance > 0:
            raise ConfigError(f"servo.tolerance: must be positive, got {self.tolerance}")


@dataclass(frozen=True)
class ServoStep:
    """One iteration: whether the state was seen, the update size, and whether it was applied."""

    iteration: int
    seen: bool
    update_size: float
    applied: bool


@dataclass(frozen=True)
class ServoResult:
    """Whether the servo converged (update below tolerance), and its iterations."""

    converged: bool
    steps: tuple[ServoStep, ...]
    reason: str = ""

    @property
    def iterations(self) -> int:
        return len(self.steps)


@dataclass
class FixedPointServo(Generic[State, Update]):
    """estimate() -> state or None; distance(state) -> update; size(update) -> float;
    apply(update) -> whether the arm accepted it; scale(update, factor) -> that update times a
    factor (negative: the way back), which enables backing off a lost state."""

    estimate: Callable[[], State | None]
    distance: Callable[[State], Update]
    size: Callable[[Update], float]
    apply: Callable[[Update], bool]
    config: ServoConfig
    scale: Callable[[Update, float], Update] | None = None

    def run(self, on_step: Callable[[ServoStep], None] | None = None) -> ServoResult:
        """Iterate until converged, refused, or out of iterations."""
        steps: list[ServoStep] = []

        def record(step: ServoStep) -> None:
            steps.append(step)
            if on_step is not None:
                on_step(step)

        last: Update | None = None  # the part of the last applied update not yet undone
        for i in range(self.config.max_iterations):
            state = self.estimate()
            if state is None:
                back = None
                if last is not None and self.scale is not None:
                    back = self.scale(last, -self.config.backoff)
                    last = self.scale(last, 1.0 - self.config.backoff) if self.apply(back) else None
                record(ServoStep(i, False, float("nan"), back is not None and last is not None))
                continue
            update = self.distance(state)
            magnitude = float(self.size(update))
            applied = self.apply(update)
            last = update
            record(ServoStep(i, True, magnitude, applied))
            if not applied:
                return ServoResult(False, tuple(steps), "the arm refused the update")
            if magnitude < self.config.tolerance:
                return ServoResult(True, tuple(steps))
        reason = f"no convergence in {self.config.max_iterations} iterations"
        if steps and not steps[-1].seen and last is not None and self.scale is not None:
            if self.apply(self.scale(last, -1.0)):
                reason += "; back where the state was last seen"
        return ServoResult(False, tuple(steps), reason)
