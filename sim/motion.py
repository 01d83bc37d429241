"""Joint motion in simulated time: the dVRK's trajectory generator, velocity- and
acceleration-limited per joint.

The dVRK moves a PSM (`move_jp`, and `move_cp` through inverse kinematics) and its jaw
(`jaw/move_jp`, one more joint of the same generator) with a joint trajectory generator limited
per joint in velocity and acceleration. Between rest and rest its synchronised joints arrive
together on a straight line in joint space with a trapezoidal speed profile: that is
`JointMotion` with acceleration limits. The simulated arm sends every command here alike, so a
`servo_*` step follows the same profile (on the dVRK it goes straight to the joint PIDs); its
steps are small (the safety layer bounds them), so that costs it a few tens of milliseconds.
Without acceleration limits a motion runs at its velocity limits from the start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.dh import PSM_LND_DH
from houston.core.errors import ConfigError
from houston.core.tool import LND_JAW

__all__ = ["DVRK_PSM_TRAJECTORY", "JointMotion", "TrajectoryLimits"]


@dataclass(frozen=True)
class TrajectoryLimits:
    """Velocity (rad/s, m/s for insertion) and acceleration (rad/s², m/s²) limits of the
    trajectory generator, per joint (6,) and for the jaw.

    The defaults are the PSM model's (`houston.core.dh`: the dVRK's own trajectory limits). The
    accelerations dominate the bench's motions: the outer joints need 1 s to reach full speed,
    so a 0.3 rad turn of the outer yaw takes 0.87 s and a 1 cm insertion 0.45 s.
    """

    velocity: tuple[float, ...] = tuple(j.velocity_limit for j in PSM_LND_DH)
    acceleration: tuple[float, ...] = tuple(j.acceleration_limit for j in PSM_LND_DH)
    jaw_velocity: float = LND_JAW.velocity_limit
    jaw_acceleration: float = LND_JAW.acceleration_limit

    def __post_init__(self) -> None:
        for name in ("velocity", "acceleration"):
            value = getattr(self, name)
            arr = np.asarray(value, dtype=float)
            if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise ConfigError(f"trajectory.{name}: expected 6 positive numbers, got {value!r}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        for name in ("jaw_velocity", "jaw_acceleration"):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not np.isfinite(value)
                or value <= 0
            ):
                raise ConfigError(f"trajectory.{name}: must be a positive number, got {value!r}")


DVRK_PSM_TRAJECTORY = TrajectoryLimits()
"""The dVRK PSM's default trajectory limits (the simulator's, `SimOptions.trajectory`)."""


class JointMotion:
    """Motor positions (n,) moving toward a goal on a straight joint-space line.

    All joints arrive together: the line is traversed at the highest speed that keeps every
    joint within its velocity limit (n,) (rad/s or m/s) and, given acceleration limits (n,)
    (rad/s², m/s²), within those too: speeding up from where it is and slowing down to stop at
    the goal (a trapezoidal profile). A new goal mid-way keeps the part of the joints' velocity
    that points toward it.

    The positions may be changed from outside between steps (a jaw stopped by the wire it
    closes on): each step starts from `q`.
    """

    def __init__(
        self, q: np.ndarray, velocity_limit: np.ndarray, acceleration_limit: np.ndarray | None = None
    ) -> None:
        self.q = np.array(q, dtype=float)
        self.goal = self.q.copy()
        self.velocity_limit = np.asarray(velocity_limit, dtype=float)
        if np.any(self.velocity_limit <= 0):
            raise ValueError("velocity limits must be positive")
        self.acceleration_limit = (
            None if acceleration_limit is None else np.asarray(acceleration_limit, float)
        )
        if self.acceleration_limit is not None and (
            self.acceleration_limit.shape != self.velocity_limit.shape or np.any(self.acceleration_limit <= 0)
        ):
            raise ValueError("acceleration limits must be positive, one per joint")
        self._speed = 0.0  # along the line, joint-space length per second

    def set_goal(self, goal: np.ndarray) -> None:
        """Move toward `goal` from where the motors are now."""
        velocity = self.velocity()
        self.goal = np.array(goal, dtype=float)
        line = self._line()
        self._speed = 0.0 if line is None else max(0.0, float(velocity @ line[0]))

    def reset(self, q: np.ndarray) -> None:
        """Teleport to q and stop (for simulator resets only)."""
        self.q = np.array(q, dtype=float)
        self.goal = self.q.copy()
        self._speed = 0.0

    @property
    def moving(self) -> bool:
        """Whether the goal is not yet reached."""
        return bool(np.any(self.goal != self.q))

    def velocity(self) -> np.ndarray:
        """Joint velocities (n,) now (with acceleration limits; zero without: there is no state
        of motion to keep between steps)."""
        line = self._line()
        if self.acceleration_limit is None or line is None:
            return np.zeros_like(self.q)
        return line[0] * self._speed

    def _line(self) -> tuple[np.ndarray, float] | None:
        """Unit direction (n,) from q to the goal and its length (joint space), None at the goal."""
        delta = self.goal - self.q
        length = float(np.linalg.norm(delta))
        return None if length == 0.0 else (delta / length, length)

    def _line_limits(self, unit: np.ndarray) -> tuple[float, float]:
        """Speed and acceleration limits along a unit joint direction (the tightest joint's)."""
        assert self.acceleration_limit is not None
        share = np.abs(unit)
        moving = share > 1e-12  # a joint with less of the line moves a negligible amount
        speed = float(np.min(self.velocity_limit[moving] / share[moving]))
        accel = float(np.min(self.acceleration_limit[moving] / share[moving]))
        return speed, accel

    def remaining_time_s(self) -> float:
        """Time (s) until the goal is reached: at the velocity limits, or on the trapezoidal
        profile from the current speed."""
        line = self._line()
        if line is None:
            return 0.0
        if self.acceleration_limit is None:
            return float(np.max(np.abs(self.goal - self.q) / self.velocity_limit))
        unit, length = line
        return _Profile(self._speed, length, *self._line_limits(unit)).duration_s

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by dt_s seconds; returns the new positions."""
        if self.acceleration_limit is not None:
            return self._step_profiled(dt_s)
        delta = self.goal - self.q
        t_needed = float(np.max(np.abs(delta) / self.velocity_limit))
        self.q = self.goal.copy() if t_needed <= dt_s * (1 + 1e-9) else self.q + delta * (dt_s / t_needed)
        return self.q

    def _step_profiled(self, dt_s: float) -> np.ndarray:
        line = self._line()
        if line is None:  # at the goal, or closer than a norm resolves
            self.q = self.goal.copy()
            self._speed = 0.0
            return self.q
        unit, length = line
        profile = _Profile(self._speed, length, *self._line_limits(unit))
        if dt_s >= profile.duration_s * (1 - 1e-12):
            self.q = self.goal.copy()
            self._speed = 0.0
        else:
            travelled, self._speed = profile.at(dt_s)
            self.q = self.q + unit * travelled
        return self.q


class _Profile:
    """The time-optimal way along a line of `length` from speed `v0` to rest at the end, within
    speed `v_max` and acceleration `a`: speed up, cruise, brake (or, too fast to stop in time
    at `a`, brake at once just hard enough)."""

    def __init__(self, v0: float, length: float, v_max: float, a: float) -> None:
        v0 = min(max(v0, 0.0), v_max)
        self.v0, self.a = v0, a
        if v0 * v0 >= 2 * a * length:  # braking already
            self.brake_a = v0 * v0 / (2 * length)
            self.v_peak, self.t_up, self.t_cruise = v0, 0.0, 0.0
            self.d_up = self.d_cruise = 0.0
            self.t_down = v0 / self.brake_a
        else:
            self.brake_a = a
            self.v_peak = min(v_max, float(np.sqrt(a * length + v0 * v0 / 2)))
            self.t_up = (self.v_peak - v0) / a
            self.d_up = (self.v_peak**2 - v0 * v0) / (2 * a)
            self.d_cruise = max(0.0, length - self.d_up - self.v_peak**2 / (2 * a))
            self.t_cruise = self.d_cruise / self.v_peak
            self.t_down = self.v_peak / a
        self.duration_s = self.t_up + self.t_cruise + self.t_down

    def at(self, t: float) -> tuple[float, float]:
        """Distance travelled and speed `t` seconds in (t before the end)."""
        if t <= self.t_up:
            return self.v0 * t + self.a * t * t / 2, self.v0 + self.a * t
        if t <= self.t_up + self.t_cruise:
            return self.d_up + self.v_peak * (t - self.t_up), self.v_peak
        tau = t - self.t_up - self.t_cruise
        travelled = self.d_up + self.d_cruise + self.v_peak * tau - self.brake_a * tau * tau / 2
        return travelled, self.v_peak - self.brake_a * tau
