"""The handover loop's settings: where on the arc the receiver grasps (`GRASP_ANGLE_RAD`), the
loop's own (`HandoverConfig`) and the verified grasp's retries (`VerifyConfig`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from houston.control.grasp_check import GraspCheckConfig
from houston.control.presentation import PresentationConfig
from houston.core.errors import ConfigError

__all__ = ["GRASP_ANGLE_RAD", "HandoverConfig", "VerifyConfig"]


@dataclass(frozen=True)
class VerifyConfig:
    """The verified grasp (method `houston_verified`): before the giver opens, the controller
    checks the receiver's grasp (`check`); on a miss the retries learn from it instead of
    repeating it. After jaws that closed on nothing (their stop angle says empty), with
    `reopen_in_place`, the receiver opens them where they are, lets the correction look again at
    the grasp height (its `refine`: the wire now between or beside the open jaws) and closes
    there. Then each of `search_offsets_m` in turn: the receiver backs off, the needle is looked
    at again, and the jaws go down that far (m) across the perceived wire from where they last
    closed (moved as the needle was seen to move), without asking the correction again (its
    answer was the miss); the first offset on the side the refinement moved the jaws toward (the signs
    as given when it did not move them). Then `fresh_attempts` closes planned afresh, the
    correction run again from the planned point (a first answer far off the wire is not near a
    search's reach). After the last miss the handover fails in phase `verify`, the giver still
    holding the needle. A needle lost before the grasp (acquisition,
    presentation or positioning failed) is acquired again up to `reacquisitions` times."""

    search_offsets_m: tuple[float, ...] = (0.003, -0.003)
    reopen_in_place: bool = True
    fresh_attempts: int = 1
    reacquisitions: int = 2

    def __post_init__(self) -> None:
        offsets = self.search_offsets_m
        if len(offsets) > 4 or not all(np.isfinite(o) and 0.0 < abs(o) <= 0.008 for o in offsets):
            raise ConfigError(
                f"verify.search_offsets_m: at most 4, each within +-0.008 m and not 0, got {offsets!r}"
            )
        if not 0 <= self.reacquisitions <= 5:
            raise ConfigError(f"verify.reacquisitions: must be within 0..5, got {self.reacquisitions!r}")
        if not 0 <= self.fresh_attempts <= 3:
            raise ConfigError(f"verify.fresh_attempts: must be within 0..3, got {self.fresh_attempts!r}")

    @property
    def max_closes(self) -> int:
        """How many times the receiver may close on the wire in one handover."""
        return 1 + int(self.reopen_in_place) + len(self.search_offsets_m) + self.fresh_attempts


# Where on the arc the receiver grasps (rad from the tip): the controller's grasp point, and the
# one demonstrations are collected and the open-loop handover grasps at.
GRASP_ANGLE_RAD = float(np.deg2rad(35.0))


@dataclass(frozen=True)
class HandoverConfig:
    """Where on the arc the receiver grasps (rad from the tip); the turns of the jaws about the
    approach the receiver may try when its wrist cannot reach the grasp square to the wire (steps
    of `approach_yaw_step_rad`, up to `approach_yaw_steps` each way), then the tilts of the
    approach about the wire when it cannot reach it from above at all (steps of
    `approach_tilt_step_rad`, up to `approach_tilt_steps` each way); approach height (m), lift
    after the grasp (m), the rule that says whether the receiver holds the needle (`check`),
    N_max, and the verified grasp (`verify`; None: the paper's single close). The grip depth
    (how far from the jaws' hinge the wire is aimed) is `LND_JAW.grip_depth_m`. How these were
    set: docs/calibration.md."""

    presentation: PresentationConfig = field(default_factory=PresentationConfig)
    grasp_angle_rad: float = GRASP_ANGLE_RAD
    approach_yaw_step_rad: float = np.deg2rad(10.0)
    approach_yaw_steps: int = 2
    approach_tilt_step_rad: float = np.deg2rad(10.0)
    approach_tilt_steps: int = 2
    approach_m: float = 0.01
    lift_m: float = 0.01
    check: GraspCheckConfig = field(default_factory=GraspCheckConfig)
    n_max: int = 50
    verify: VerifyConfig | None = None

    def __post_init__(self) -> None:
        step, steps = self.approach_yaw_step_rad, self.approach_yaw_steps
        if not (np.isfinite(step) and 0 <= step <= np.pi / 4):
            raise ConfigError(f"handover.approach_yaw_step_rad: must be within 0..pi/4 rad, got {step!r}")
        if not 0 <= steps <= 4:
            raise ConfigError(f"handover.approach_yaw_steps: must be within 0..4, got {steps!r}")
        step, steps = self.approach_tilt_step_rad, self.approach_tilt_steps
        if not (np.isfinite(step) and 0 <= step <= np.pi / 8):
            raise ConfigError(f"handover.approach_tilt_step_rad: must be within 0..pi/8 rad, got {step!r}")
        if not 0 <= steps <= 3:
            raise ConfigError(f"handover.approach_tilt_steps: must be within 0..3, got {steps!r}")
