"""`houston datagen`: the simulator's segmentation samples written to a resumable dataset.

The renderer (`houston.sim.datagen`) draws every sample from (seed, set, id) alone; the
dataset (`houston.perception.dataset`) stores it, so an interrupted run resumes exactly.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from houston.core.segmentation_data import EMPTY_SET, FLOATING_SET, IN_GRIPPER_SET, SETS
from houston.perception.dataset import DatasetWriter
from houston.sim.datagen import SAMPLERS
from houston.sim.datagen_config import DatagenConfig
from houston.sim.world import SimWorld

__all__ = ["generate"]


def generate(
    out: Path, cfg: DatagenConfig, world: SimWorld | None = None, progress: bool = True
) -> dict[str, int]:
    """Write (or complete) the sets under out/floating, out/in_gripper and out/empty; returns set sizes."""
    world = world or SimWorld()
    Path(out).mkdir(parents=True, exist_ok=True)
    made_by = {"command": "houston datagen", "config": asdict(cfg)}
    (Path(out) / "datagen.json").write_text(json.dumps(made_by, indent=2) + "\n")
    counts = {FLOATING_SET: cfg.floating, IN_GRIPPER_SET: cfg.in_gripper, EMPTY_SET: cfg.empty}
    sizes = {}
    for k, kind in enumerate(SETS):
        make, count = SAMPLERS[kind], counts[kind]
        writer = DatasetWriter(Path(out) / kind)
        done = writer.done_ids()
        todo = [i for i in range(count) if i not in done]
        for i in tqdm(todo, desc=f"datagen {kind}", disable=not progress or not todo, unit="pair"):
            rng = np.random.default_rng([cfg.seed, k, i])
            writer.append(i, *make(world, rng, cfg))
        sizes[kind] = len(writer.done_ids())
    return sizes
