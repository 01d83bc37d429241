"""The segmentation data's sets and what a sample's manifest entry says about its appearance,
shared by the renderer that writes them (`houston.sim.datagen`) and the trainer that reads them
(`houston.perception.train_seg`).

An in-gripper entry's `appearance` is `BENCH_APPEARANCE` (the bench as it is: the paper's hand-labelled real
images) or `RANDOMISED_APPEARANCE` (drape, light and tools drawn at random: simulated data, like the
floating set). Entries written before the field existed are the bench's.

A data folder holds one sub-folder per set in `SETS`: floating needles, needles in a gripper, and
bench scenes with no needle (older folders lack the last).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = [
    "APPEARANCE_FIELD",
    "BENCH_APPEARANCE",
    "EMPTY_SET",
    "FLOATING_SET",
    "IN_GRIPPER_SET",
    "RANDOMISED_APPEARANCE",
    "SETS",
    "is_bench_appearance",
]

FLOATING_SET = "floating"
IN_GRIPPER_SET = "in_gripper"
EMPTY_SET = "empty"
SETS = (FLOATING_SET, IN_GRIPPER_SET, EMPTY_SET)
"""The sets in the order they are rendered (their index seeds each sample's draw)."""

APPEARANCE_FIELD = "look"  # the key manifests are stored under
BENCH_APPEARANCE = "bench"
RANDOMISED_APPEARANCE = "randomised"


def is_bench_appearance(entry: Mapping[str, Any]) -> bool:
    """Whether a sample shows the bench's own appearance."""
    return entry.get(APPEARANCE_FIELD, BENCH_APPEARANCE) == BENCH_APPEARANCE
