"""The scorer: ground truth about the needle, for evaluation only (never for the controller)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from houston.core.rig import GroundTruth, SimControl

__all__ = ["Scorer", "Verdict", "handover_verdict"]


@dataclass(frozen=True)
class Verdict:
    """Whether a handover succeeded and why not."""

    success: bool
    reason: str


def handover_verdict(truth: GroundTruth, receiver: str) -> Verdict:
    """A handover to `receiver` succeeded if it alone holds the needle."""
    if truth.holders == (receiver,):
        return Verdict(True, "receiver holds the needle")
    if not truth.holders:
        return Verdict(False, "needle dropped: the receiver's jaws closed beside the wire")
    return Verdict(False, f"needle held by {', '.join(truth.holders)}")


class Scorer:
    """Reads a simulator's ground truth."""

    def __init__(self, sim: SimControl) -> None:
        self._sim = sim

    def holders(self) -> tuple[str, ...]:
        """Arms whose jaws hold the needle, in the order they grasped it."""
        return self._sim.ground_truth().holders

    def T_world_needle(self) -> np.ndarray:
        """True pose of the needle (4, 4)."""
        return self._sim.ground_truth().T_world_needle

    def dropped(self) -> bool:
        """Whether no jaw holds the needle."""
        return not self._sim.ground_truth().holders

    def verdict(self, receiver: str) -> Verdict:
        """The verdict on a handover to `receiver`."""
        return handover_verdict(self._sim.ground_truth(), receiver)
