"""`houston collect`: demonstrations for the chosen receiving arms, with how they were made."""

import json

import pytest

from houston.control.demos import COLLECT_MANIFEST, DemoDataset, OffsetConfig
from houston.server.datasets.demonstrations import collect_demonstrations
from houston.sim.world import SimWorld


@pytest.mark.slow
def test_collect_for_one_arm_writes_its_samples_and_how_they_were_made(tmp_path):
    world = SimWorld()
    offsets = OffsetConfig(placements=4)
    counts = collect_demonstrations(
        world, tmp_path, demos_per_arm=1, seed=3, progress=False, offsets=offsets, receivers=("PSM2",)
    )
    entries = DemoDataset(tmp_path).entries()
    assert set(counts) == {"PSM2"} and counts["PSM2"] == len(entries) > 0
    assert {e["arm"] for e in entries} == {"PSM2"} and {e["source"] for e in entries} == {"auto"}
    assert all(abs(e["offset_mm"]) >= offsets.min_offset_mm for e in entries)
    made_by = json.loads((tmp_path / COLLECT_MANIFEST).read_text())
    assert made_by["command"].endswith("--demos 1 --seed 3 --arms PSM2")
    assert made_by["offsets"]["placements"] == 4
    # resuming: the demonstration is already there, nothing is added
    collect_demonstrations(world, tmp_path, demos_per_arm=1, seed=3, progress=False, receivers=("PSM2",))
    assert len(DemoDataset(tmp_path).entries()) == len(entries)
