"""Joint motion in simulated time: each joint moves toward its goal no faster than its limit."""

from __future__ import annotations

import numpy as np


class JointMotion:
    """Motor positions (n,) moving toward a goal on a straight joint-space line.

    All joints arrive together: the line is traversed at the highest speed that keeps every
    joint within its velocity limit (n,) (rad/s or m/s).
    """

    def __init__(self, q: np.ndarray, velocity_limit: np.ndarray) -> None:
        self.q = np.array(q, dtype=float)
        self.goal = self.q.copy()
        self.velocity_limit = np.asarray(velocity_limit, dtype=float)
        if np.any(self.velocity_limit <= 0):
            raise ValueError("velocity limits must be positive")

    def set_goal(self, goal: np.ndarray) -> None:
        """Move toward `goal` from where the motors are now."""
        self.goal = np.array(goal, dtype=float)

    def reset(self, q: np.ndarray) -> None:
        """Teleport to q and stop (for simulator resets only)."""
        self.q = np.array(q, dtype=float)
        self.goal = self.q.copy()

    @property
    def moving(self) -> bool:
        """Whether the goal is not yet reached."""
        return bool(np.any(self.goal != self.q))

    def remaining_time_s(self) -> float:
        """Time (s) until the goal is reached at the velocity limits."""
        return float(np.max(np.abs(self.goal - self.q) / self.velocity_limit))

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by dt_s seconds; returns the new positions."""
        delta = self.goal - self.q
        t_needed = float(np.max(np.abs(delta) / self.velocity_limit))
        self.q = self.goal.copy() if t_needed <= dt_s * (1 + 1e-9) else self.q + delta * (dt_s / t_needed)
        return self.q
