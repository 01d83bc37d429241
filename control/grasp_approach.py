"""The receiver's approach to the grasp: the jaw poses that grasp the wire alike, in the order
to try (`approach_candidates`: either jaw first, turned about the approach, tilted about the
wire), sending the first one the arm accepts (`send_approach`) and moving along the approach
(`along_approach`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from houston.control.handover_config import HandoverConfig
from houston.core.interfaces import Arm, CommandResult
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, make_T, rot_x, rot_z

__all__ = ["along_approach", "approach_candidates", "send_approach"]


def _steps_each_way(step: float, steps: int) -> list[float]:
    """0, then +-step, +-2 step, ... up to `steps` each way."""
    return [0.0] + [sign * k * step for k in range(1, steps + 1) for sign in (1.0, -1.0)]


def approach_candidates(
    T_grasp: np.ndarray,
    yaw_step_rad: float,
    yaw_steps: int,
    tilt_step_rad: float = 0.0,
    tilt_steps: int = 0,
) -> list[np.ndarray]:
    """Jaw poses T_world_tool (4, 4) that grasp the wire as `T_grasp` does, in the order to try:
    either jaw first (half a turn about the approach), then each turned by one, two, ...
    `yaw_step_rad` about the approach, either way (the wire then crosses the jaws obliquely);
    then all of those with the approach tilted by one, two, ... `tilt_step_rad` about the wire
    (the jaws' x axis through the grip point: the jaws still close across the wire, from the
    side). Every candidate keeps the grip point (`LND_JAW.grip_depth_m` along the approach)."""
    to_grip = make_T(p=np.array([0.0, 0.0, LND_JAW.grip_depth_m]))
    tilts = [
        to_grip @ make_T(rot_x(tilt)) @ inv_T(to_grip) for tilt in _steps_each_way(tilt_step_rad, tilt_steps)
    ]
    return [
        T_grasp @ T_tilt @ make_T(rot_z(flip + yaw))
        for T_tilt in tilts
        for yaw in _steps_each_way(yaw_step_rad, yaw_steps)
        for flip in (0.0, np.pi)
    ]


def send_approach(
    arm: Arm,
    T_grasp: np.ndarray,
    approach_m: float,
    cfg: HandoverConfig,
    on_try: Callable[[np.ndarray], None] | None = None,
) -> tuple[np.ndarray, CommandResult]:
    """Send `arm` `approach_m` (m) above the grasp, trying `approach_candidates` of `T_grasp`
    (T_world_tool, (4, 4)) in order until one is accepted; `on_try` hears each approach pose
    before it is sent. The jaw pose tried last and the arm's answer to it."""
    command = CommandResult(False, "no approach tried")
    T_jaws = T_grasp
    for T_jaws in approach_candidates(
        T_grasp,
        cfg.approach_yaw_step_rad,
        cfg.approach_yaw_steps,
        cfg.approach_tilt_step_rad,
        cfg.approach_tilt_steps,
    ):
        T_pre = T_jaws @ make_T(p=np.array([0.0, 0.0, -approach_m]))
        if on_try is not None:
            on_try(T_pre)
        command = arm.move_cp(T_pre)
        if command.accepted:
            break
    return T_jaws, command


def along_approach(arm: Arm, distance_m: float) -> CommandResult:
    """Move the tool `distance_m` (m) along its approach axis (tool z: + toward the jaws' tips,
    down onto the wire; - back up) from where the encoders say it is."""
    return arm.move_cp(arm.measured_cp() @ make_T(p=np.array([0.0, 0.0, distance_m])))
