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


@pytest.mark.slow
def test_collect_after_a_handover_starts_where_a_chains_second_handover_starts(tmp_path):
    """With one handover first, PSM2's demonstration is made after PSM2 handed the needle to PSM1
    and PSM1 gives it back: PSM1 holds it as PSM1's grasp left it, not in a start configuration."""
    world = SimWorld()
    offsets = OffsetConfig(placements=2)
    collect_demonstrations(
        world,
        tmp_path,
        demos_per_arm=1,
        seed=3,
        progress=False,
        offsets=offsets,
        receivers=("PSM2",),
        after_handovers=1,
    )
    entries = DemoDataset(tmp_path).entries()
    assert entries and all(e["after_handovers"] == 1 and e["arm"] == "PSM2" for e in entries)
    assert json.loads((tmp_path / COLLECT_MANIFEST).read_text())["command"].endswith("--after-handovers 1")


def test_collect_refuses_more_handovers_first_than_it_allows(tmp_path):
    from houston.server.cli import main

    assert main(["collect", "--out", str(tmp_path / "d"), "--after-handovers", "6"]) == 2
    assert not (tmp_path / "d").exists()
