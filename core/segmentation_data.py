"""What a segmentation sample's manifest entry says about its appearance, shared by the renderer that
writes it (`houston.sim.datagen`) and the trainer that reads it (`houston.perception.train_seg`).

An in-gripper entry's `appearance` is `BENCH_APPEARANCE` (the bench as it is: the paper's hand-labelled real
images) or `RANDOMISED_APPEARANCE` (drape, light and tools drawn at random: simulated data, like the
floating set). Entries written before the field existed are the bench's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["APPEARANCE_FIELD", "BENCH_APPEARANCE", "RANDOMISED_APPEARANCE", "is_bench_appearance"]

APPEARANCE_FIELD = "look"  # the key manifests are stored under
BENCH_APPEARANCE = "bench"
RANDOMISED_APPEARANCE = "randomised"


def is_bench_appearance(entry: Mapping[str, Any]) -> bool:
    """Whether a sample shows the bench's own appearance."""
    return entry.get(APPEARANCE_FIELD, BENCH_APPEARANCE) == BENCH_APPEARANCE
