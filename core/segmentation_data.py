"""What a segmentation sample's manifest entry says about its look, shared by the renderer that
writes it (`houston.sim.datagen`) and the trainer that reads it (`houston.perception.train_seg`).

An in-gripper entry's `look` is `BENCH_LOOK` (the bench as it is: the paper's hand-labelled real
images) or `RANDOMISED_LOOK` (drape, light and tools drawn at random: simulated data, like the
floating set). Entries written before the field existed are the bench's.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

LOOK_FIELD = "look"
BENCH_LOOK = "bench"
RANDOMISED_LOOK = "randomised"


def is_bench_look(entry: Mapping[str, Any]) -> bool:
    """Whether a sample shows the bench's own look."""
    return entry.get(LOOK_FIELD, BENCH_LOOK) == BENCH_LOOK
