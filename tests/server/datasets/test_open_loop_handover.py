"""The open-loop handover: exact without cable error, about half the time with it."""

import numpy as np
import pytest

from houston.server.datasets.open_loop_handover import open_loop_grid, open_loop_handover
from houston.sim.cable_error import CableErrorConfig
from houston.sim.rig import sim_rig
from houston.sim.world import SimOptions, SimWorld


@pytest.mark.slow
def test_without_cable_error_every_configuration_hands_over():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    outcomes = open_loop_grid(sim_rig(world))
    assert len(outcomes) == 56
    failed = [(o.config_id, o.giver, o.reason) for o in outcomes if not o.success]
    assert not failed
    assert max(o.lateral_error_mm for o in outcomes) < 0.1


@pytest.mark.slow
def test_cable_error_makes_open_loop_grasping_miss_often():
    world = SimWorld()
    outcomes = open_loop_grid(sim_rig(world), seed=0, config_ids=tuple(range(0, 28, 2)))  # 28 handovers
    rate = np.mean([o.success for o in outcomes])
    assert 0.1 < rate < 0.8
    missed = [o for o in outcomes if not o.success]
    assert all("dropped" in o.reason or "held by" in o.reason for o in missed)


def test_same_seed_same_outcome():
    world = SimWorld()
    rig = sim_rig(world)
    a = open_loop_handover(rig, 11, "PSM2", seed=3)
    b = open_loop_handover(rig, 11, "PSM2", seed=3)
    assert (a.success, a.reason, a.sim_time_s) == (b.success, b.reason, b.sim_time_s)
    assert a.lateral_error_mm == pytest.approx(b.lateral_error_mm)


@pytest.mark.slow
def test_events_are_reported_in_time_order():
    world = SimWorld()
    events = []
    open_loop_handover(sim_rig(world), 0, on_event=lambda t, text: events.append((t, text)))
    times = [t for t, _ in events]
    assert times == sorted(times) and len(events) >= 5
    assert events[-1][1].startswith("scorer:")
