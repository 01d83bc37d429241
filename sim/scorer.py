"""The scorer: ground truth about the needle, for evaluation only (never for the controller)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.sim.world import SimWorld


@dataclass(frozen=True)
class Verdict:
    """Whether a handover succeeded and why not."""

    success: bool
    reason: str


class Scorer:
    """Reads the simulator's ground truth."""

    def __init__(self, world: SimWorld) -> None:
        self._world = world

    def holders(self) -> tuple[str, ...]:
        """Arms whose jaws hold the needle, in the order they grasped it."""
        return tuple(self._world.holders)

    def T_world_needle(self) -> np.ndarray:
        """True pose of the needle (4, 4)."""
        return self._world.T_world_needle()

    def dropped(self) -> bool:
        """Whether no jaw holds the needle."""
        return not self._world.holders

    def verdict(self, receiver: str) -> Verdict:
        """A handover to `receiver` succeeded if it alone holds the needle."""
        holders = self.holders()
        if holders == (receiver,):
            return Verdict(True, "receiver holds the needle")
        if not holders:
            return Verdict(False, "needle dropped: the receiver's jaws closed beside the wire")
        return Verdict(False, f"needle held by {', '.join(holders)}")
