"""Timed camera reads cost time on the rig's clock: a frame interval per frame plus the perception latency
per estimate or crop, counted once each; a robot's clock adds nothing; a handover takes the
order of time the paper reports on the robot."""

from dataclasses import replace

import pytest

from houston.control.methods import build_controller
from houston.control.read_listeners import ListenedObserver
from houston.control.timed_reads import LatencyObserver
from houston.core.clock import LatencyModel, WallClock
from houston.core.interfaces import Roi
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

FRAME_S = 1 / 30


@pytest.fixture(scope="module")
def world(gentle_sim_options):
    w = SimWorld(options=gentle_sim_options)
    yield w
    w.close()


def _controller(rig, method="open_loop", **kwargs):
    return build_controller(rig, method, 0.0125, **kwargs), rig.clock


def _look(controller, clock, observer):
    """Simulated seconds one estimate of the needle in PSM1's jaws costs."""
    before = clock.now_s()
    observer.observe(controller.arms["PSM1"])
    return clock.now_s() - before


def test_a_stereo_look_costs_one_frame_plus_the_estimate_once(world):
    world.reset(0, seed=1)
    latency = LatencyModel(segmentation_s=0.02, triangulation_s=0.002, ransac_s=0.005)
    controller, clock = _controller(sim_rig(world), latency=latency)
    # the hold check uses the same counted observer: one wrap, not two
    assert isinstance(controller.hold_observer, LatencyObserver)
    assert controller.observer.observer is controller.hold_observer
    expected = FRAME_S + 0.027
    for _ in range(3):
        assert _look(controller, clock, controller.observer) == pytest.approx(expected, abs=1e-9)
    assert _look(controller, clock, controller.hold_observer) == pytest.approx(expected, abs=1e-9)
    # the world's own time follows within half a physics step
    t0 = world.time_s
    _look(controller, clock, controller.observer)
    assert world.time_s - t0 == pytest.approx(expected, abs=world.dt_s)


def test_a_tap_sees_the_counted_estimate_and_adds_nothing(world):
    world.reset(0, seed=1)
    seen = []
    controller, clock = _controller(sim_rig(world), wrap_observer=lambda o: ListenedObserver(o, seen.append))
    assert _look(controller, clock, controller.observer) == pytest.approx(
        FRAME_S + LatencyModel().stereo_rgb_s, abs=1e-9
    )
    assert len(seen) == 1


def test_a_grasp_policy_crop_costs_a_frame_plus_its_inference(world):
    world.reset(0, seed=1)
    latency = LatencyModel(grasp_policy_s=0.05)
    rig = sim_rig(world)
    controller, clock = _controller(rig, "houston", latency=latency)
    cameras = controller.correction.cameras
    for name in ("stereo_left", "overhead"):
        before = clock.now_s()
        cameras[name].read(Roi(0, 0, 40, 30))
        assert clock.now_s() - before == pytest.approx(FRAME_S + 0.05, abs=1e-9)
    # the rig's own cameras (a console's view, a recorder) cost the controller nothing
    before = clock.now_s()
    rig.cameras["overhead"].read(Roi(0, 0, 40, 30))
    assert clock.now_s() == before


def test_a_depth_look_costs_one_frame_plus_ransac(world):
    world.reset(0, seed=1)
    latency = LatencyModel(ransac_s=0.004)
    controller, clock = _controller(sim_rig(world), "depth_based", latency=latency)
    assert _look(controller, clock, controller.observer) == pytest.approx(FRAME_S + 0.004, abs=1e-9)
    assert _look(controller, clock, controller.hold_observer) == pytest.approx(
        FRAME_S + latency.stereo_rgb_s, abs=1e-9
    )


def test_measured_latency_is_the_estimates_own_wall_time(world):
    import time

    world.reset(0, seed=1)
    controller, clock = _controller(sim_rig(world), latency=LatencyModel(measured=True))
    wall = time.perf_counter()
    spent = _look(controller, clock, controller.observer)
    wall = time.perf_counter() - wall
    assert FRAME_S < spent < FRAME_S + wall


@pytest.mark.parametrize("clock", [WallClock(), None])
def test_a_robot_style_clock_advances_nothing(world, clock):
    world.reset(0, seed=1)
    rig = replace(sim_rig(world), clock=clock)
    controller = build_controller(rig, "houston", 0.0125)
    t0 = world.time_s
    controller.observer.observe(controller.arms["PSM1"])
    controller.correction.cameras["overhead"].read(Roi(0, 0, 40, 30))
    assert world.time_s == t0


@pytest.mark.slow
def test_a_handover_takes_simulated_seconds_of_the_papers_order(world):
    """21-24 s per HOUSTON handover on the robot; the simulator, counting looks and moving at
    the dVRK's trajectory limits, takes several seconds (it was 2.7 s with free looks and
    constant-speed moves)."""
    world.reset(0, seed=0)
    controller = build_controller(sim_rig(world), "houston", world.needle.radius_m)
    result = controller.handover("PSM1")
    assert result.success and tuple(world.holders) == ("PSM2",)
    assert 5.0 < world.time_s < 40.0
