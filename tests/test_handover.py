"""The handover loop from perception (Open Loop grasp), judged against ground truth."""

import pytest

from houston.sim.controller_rig import sim_handover_controller, sim_observer
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def bench():
    world = SimWorld()
    events = []
    controller = sim_handover_controller(world, sim_observer(world), on_event=events.append)
    yield world, controller, events
    world.close()


@pytest.mark.parametrize("config_id", [5, 15])
def test_a_handover_from_perception_and_its_verdict_agree_with_ground_truth(bench, config_id):
    world, controller, events = bench
    world.reset(config_id, seed=config_id)
    events.clear()
    result = controller.handover("PSM1")
    assert result.success == (tuple(world.holders) == ("PSM2",))
    assert result.success
    phases = [e.phase for e in events]
    for phase in ("acquire", "position", "grasp", "release", "check"):
        assert phase in phases
    assert phases.index("acquire") < phases.index("grasp") < phases.index("release") < phases.index("check")


def test_roles_swap_between_handovers(bench):
    world, controller, _ = bench
    world.reset(3, seed=3)
    results = controller.run("PSM1", n_max=2)
    assert results[0].receiver == "PSM2"
    if results[0].success and len(results) > 1:
        assert results[1].giver == "PSM2" and results[1].receiver == "PSM1"
