"""`houston collect --self-supervised`: the robot's own demonstrations read no truth, and the
scorer beside them audits their labels."""

import json
import sys

import pytest

from houston.control.demos import COLLECT_MANIFEST, DemoDataset, OffsetConfig
from houston.core.errors import HoustonError
from houston.server.datasets.label_audit import TRUTH_FILE, TruthScorer, audit_labels
from houston.server.datasets.self_demonstrations import (
    PROBING_LOG,
    ResetOnly,
    SelfCollectConfig,
    TruthRefused,
    collect_self_demonstrations,
)
from houston.sim.needle import needle_by_id
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


class TruthAccessed(HoustonError):
    pass


def _caller_is_the_simulator() -> bool:
    return sys._getframe(2).f_globals.get("__name__", "").startswith("houston.sim.")


def guard_truth(world: SimWorld) -> SimWorld:
    """`world` whose truth (true poses, the needle, who holds it) raises when anything but the
    simulator itself asks for it."""
    for name in ("T_world_tool_true", "T_world_needle", "needle_points_world", "T_world_plate"):
        original = getattr(world, name)

        def guarded(*args, _original=original, _name=name, **kwargs):
            if not _caller_is_the_simulator():
                raise TruthAccessed(f"truth read: {_name}")
            return _original(*args, **kwargs)

        setattr(world, name, guarded)

    class Guarded(type(world)):
        @property
        def holders(self):
            if not _caller_is_the_simulator():
                raise TruthAccessed("truth read: holders")
            return self.__dict__["_holders"]

        @holders.setter
        def holders(self, value):
            self.__dict__["_holders"] = value

    holders = world.__dict__.pop("holders")
    world.__class__ = Guarded
    world.holders = holders
    return world


def _config(placements: int = 3) -> SelfCollectConfig:
    return SelfCollectConfig(offsets=OffsetConfig(placements=placements))


def test_the_reset_only_services_refuse_the_truth():
    calls = []
    sim = ResetOnly(lambda config_id, **kw: calls.append((config_id, kw)))
    sim.reset(4, seed=2, giver="PSM2")
    assert calls == [(4, {"needle_id": 1, "seed": 2, "giver": "PSM2"})]
    for ask in (sim.ground_truth, lambda: sim.settle(1.0), sim.release_plate):
        with pytest.raises(TruthRefused):
            ask()


def test_the_guard_raises_on_truth_read_from_outside_the_simulator():
    world = guard_truth(SimWorld())
    world.reset(0)
    with pytest.raises(TruthAccessed):
        world.T_world_needle()
    with pytest.raises(TruthAccessed):
        world.holders  # noqa: B018
    rig = sim_rig(world)
    rig.arms["PSM1"].jaw_move(0.3)
    assert rig.arms["PSM1"].wait(2.0)  # the simulator itself still reads it


@pytest.mark.slow
def test_a_self_supervised_demonstration_completes_on_a_rig_that_raises_on_any_truth(tmp_path):
    world = guard_truth(SimWorld())
    counts = collect_self_demonstrations(
        sim_rig(world),
        tmp_path,
        needle_by_id(1).radius_m,
        demos_per_arm=1,
        progress=False,
        config=_config(),
        receivers=("PSM2",),
    )
    entries = DemoDataset(tmp_path).entries()
    assert counts.get("PSM2", 0) == len(entries) > 0
    assert all(
        e["supervision"] == "self" and {"demo", "config_id", "seed", "probes"} <= set(e) for e in entries
    )
    (attempt,) = [json.loads(line) for line in (tmp_path / PROBING_LOG).read_text().splitlines()]
    assert attempt["found"] and attempt["probes"] > 0 and attempt["demo_s"] > attempt["probe_s"] > 0
    made_by = json.loads((tmp_path / COLLECT_MANIFEST).read_text())
    assert made_by["supervision"] == "self" and "--self-supervised" in made_by["command"]
    assert not (tmp_path / TRUTH_FILE).exists()


@pytest.mark.slow
def test_the_scorer_records_the_truth_beside_each_sample_and_the_audit_counts_it(tmp_path):
    world = SimWorld()
    collect_self_demonstrations(
        sim_rig(world),
        tmp_path,
        needle_by_id(1).radius_m,
        demos_per_arm=1,
        seed=1,
        progress=False,
        config=_config(6),
        receivers=("PSM1",),
        listener=TruthScorer(world, tmp_path),
    )
    rows = audit_labels(tmp_path)
    assert sum(r.samples for r in rows) == len(DemoDataset(tmp_path).entries()) > 0
    truth = [json.loads(line) for line in (tmp_path / TRUTH_FILE).read_text().splitlines()]
    # the labels point back over the wire: far offsets (3 mm and more) are labelled as the truth says
    far = [t for t in truth if abs(t["axis_mm"]) >= 3.0]
    assert far and all(t["label"] == (-1 if t["axis_mm"] > 0 else 1) for t in far)
