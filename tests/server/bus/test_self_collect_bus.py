"""The robot's own demonstrations over the bus, against a simulator node: the collection sees only
the bus's arms, cameras and the scene reset, and completes a demonstration."""

import json

import pytest

from houston.control.demos import DemoDataset, OffsetConfig
from houston.core.bench import load_bench_config
from houston.server.bus.lockstep import lockstep_sim_rig
from houston.server.datasets.self_demonstrations import (
    PROBING_LOG,
    SelfCollectConfig,
    collect_self_demonstrations,
)
from houston.sim.needle import needle_by_id

pytestmark = [pytest.mark.bus, pytest.mark.slow]


def test_a_self_supervised_demonstration_over_the_bus(tmp_path):
    bus_rig = lockstep_sim_rig(load_bench_config())
    try:
        counts = collect_self_demonstrations(
            bus_rig.rig,
            tmp_path,
            needle_by_id(1).radius_m,
            demos_per_arm=1,
            seed=0,
            progress=False,
            config=SelfCollectConfig(offsets=OffsetConfig(placements=2)),
            receivers=("PSM2",),
        )
    finally:
        bus_rig.close()
    (attempt,) = [json.loads(line) for line in (tmp_path / PROBING_LOG).read_text().splitlines()]
    assert attempt["found"], attempt["reason"]
    assert counts["PSM2"] == len(DemoDataset(tmp_path).entries()) > 0
