"""The handover loop from perception (Open Loop grasp), judged against ground truth."""

import numpy as np
import pytest

from houston.control.handover import HandoverController
from houston.control.needle_observer import NeedleObserver
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.segnet import Segmenter
from houston.sim.arm import SimArm
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def bench():
    world = SimWorld()
    observer = NeedleObserver(
        SimCamera(world, "stereo_left"),
        SimCamera(world, "stereo_right"),
        StereoNeedleEstimator(Segmenter()),
        0.0125,
    )
    events = []
    controller = HandoverController(
        {name: SimArm(world, name) for name in world.arms},
        {name: world.arms[name].home for name in world.arms},
        observer,
        world.kinematics,
        np.array(world.bench.world.workspace_center_m),
        world.cameras["stereo_left"].T_world_camera[:3, 3],
        on_event=events.append,
    )
    yield world, controller, events
    world.close()


@pytest.mark.parametrize("config_id", [3, 21])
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
