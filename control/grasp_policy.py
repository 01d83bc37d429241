"""Phase 2: the learned grasp correction, π_x then π_y, with the paper's step decay.

Each axis steps the receiver by the current step along its world axis in the direction the
ensemble votes; the step is multiplied by β = 0.5 whenever the vote flips, and the axis is done
once the step falls below 0.2 mm. Then the handover descends 1 cm and closes the jaws.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from houston.control.crops import AXES, CROPS, ego_crop
from houston.control.demos import axis_vector, translate
from houston.control.errors import ConfigError
from houston.control.grasp_net import Ensemble, shipped_policy
from houston.control.interfaces import Arm, Camera


@dataclass(frozen=True)
class GraspPolicyConfig:
    """Initial step (m), decay β, stop threshold (m), iteration cap per axis, grip depth (m)."""

    initial_step_m: float = 0.002
    beta: float = 0.5
    min_step_m: float = 0.0002
    max_iterations: int = 25
    grip_depth_m: float = 0.006

    def __post_init__(self) -> None:
        if not 0 < self.beta < 1:
            raise ConfigError(f"grasp.beta: must be in (0, 1), got {self.beta}")
        if not 0 < self.min_step_m < self.initial_step_m:
            raise ConfigError("grasp: need 0 < min_step_m < initial_step_m")


def decayed_steps(directions: list[int], cfg: GraspPolicyConfig) -> list[float]:
    """The step (m) taken after each vote: halved whenever the vote flips (pure rule)."""
    step, previous, out = cfg.initial_step_m, None, []
    for d in directions:
        if previous is not None and d != previous:
            step *= cfg.beta
        out.append(step)
        previous = d
    return out


class LearnedCorrection:
    """π_x then π_y on ego-centric crops, for one receiving arm at a time."""

    def __init__(
        self,
        policies: dict[tuple[str, str], Ensemble],
        cameras: dict[str, Camera],
        config: GraspPolicyConfig | None = None,
        on_step: Callable[[str, int, float], None] | None = None,
    ) -> None:
        self.policies = policies
        self.cameras = cameras
        self.config = config or GraspPolicyConfig()
        self.on_step = on_step

    @staticmethod
    def shipped(cameras: dict[str, Camera], config: GraspPolicyConfig | None = None) -> LearnedCorrection:
        """The shipped ensembles for both arms and axes."""
        policies = {
            (arm, axis): Ensemble.load(shipped_policy(arm, axis)) for arm in ("PSM1", "PSM2") for axis in AXES
        }
        return LearnedCorrection(policies, cameras, config)

    def correct(self, receiver: Arm) -> None:
        cfg = self.config
        for axis in AXES:
            policy = self.policies[(receiver.name, axis)]
            spec = CROPS[axis]
            step, previous = cfg.initial_step_m, None
            for i in range(cfg.max_iterations):
                direction = policy.direction(
                    ego_crop(self.cameras[spec.camera], receiver, spec, cfg.grip_depth_m)
                )
                if previous is not None and direction != previous:
                    step *= cfg.beta
                if step < cfg.min_step_m:
                    break
                if self.on_step is not None:
                    self.on_step(axis, i, step * direction)
                if not translate(receiver, direction * step * axis_vector(axis)):
                    break
                previous = direction
        return None
