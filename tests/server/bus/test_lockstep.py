"""Lockstep over the bus: a paused simulator node stepped by the controller's clock and arms, so
a trial over the bus repeats exactly whoever else reads or subscribes."""

from dataclasses import replace

import numpy as np
import pytest

from houston.control.methods import build_controller
from houston.core.bench import load_bench_config
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import image_key
from houston.server.bus.lockstep import lockstep_sim_rig
from houston.server.bus.zenoh_session import client_bus, open_session
from houston.server.recordings.writer import TrialRecorder
from houston.sim.needle import needle_by_id

pytestmark = [pytest.mark.bus, pytest.mark.slow]

CONFIG, GIVER, SEED = 5, "PSM1", 17


@pytest.fixture(scope="module")
def bus_rig():
    rig = lockstep_sim_rig(load_bench_config())
    yield rig
    rig.close()


def _trial(bus_rig, recorder: TrialRecorder | None = None):
    rig = bus_rig.rig
    rig.sim.reset(CONFIG, seed=SEED, giver=GIVER)
    if recorder is not None:
        rig = replace(rig, cameras=recorder.wrap_cameras(rig.cameras))
        recorder.attach(None, rig.arms)
    events = []

    def on_event(e):
        size = e.update_size if np.isfinite(e.update_size) else None
        events.append((round(rig.clock.now_s(), 9), e.arm, e.phase, e.text, size))
        if recorder is not None:
            recorder.event(e)

    controller = build_controller(
        rig,
        "houston",
        needle_by_id(1).radius_m,
        on_event=on_event,
        wrap_observer=None if recorder is None else recorder.wrap_observer,
    )
    result = controller.handover(GIVER)
    return events, (result.success, result.phase, result.reason), rig.sim.ground_truth()


def test_the_clock_steps_a_paused_node_in_whole_physics_steps(bus_rig):
    rig = bus_rig.rig
    rig.sim.reset(0)
    dt = rig.bench.world.physics_dt_s
    start = rig.clock.now_s()
    rig.clock.elapse(2.4 * dt)  # two steps now, the 0.4 carried
    assert rig.sim.replied_time_s() == pytest.approx(start + 2 * dt, abs=1e-9)
    rig.clock.elapse(0.2 * dt)  # 0.6 owed: one more step
    assert rig.sim.replied_time_s() == pytest.approx(start + 3 * dt, abs=1e-9)
    assert rig.clock.now_s() == pytest.approx(start + 2.6 * dt, abs=1e-9)
    before = rig.arms["PSM1"].measured_jp()
    assert rig.arms["PSM1"].wait(1.0)  # at rest already: no time passes
    np.testing.assert_array_equal(rig.arms["PSM1"].measured_jp(), before)


def test_a_trial_over_the_bus_repeats_exactly_whoever_watches(bus_rig, tmp_path):
    """The same trial three times: unrecorded; recorded; and with a second client on the bus
    subscribed to the arms' state and a camera's full images (which makes the node render them).
    The same events at the same simulated instants, the same result and the same true poses."""
    plain = _trial(bus_rig)
    recorder = TrialRecorder()
    recorded = _trial(bus_rig, recorder)
    assert recorder.write(tmp_path / "recorded", verdict={}).stat().st_size > 10_000
    bus = bus_rig.connection.bus
    second = BusConnection(open_session(client_bus(bus.connect[0])), client_bus(bus.connect[0]))
    try:
        for key in (*bus_rig.rig.arms["PSM1"].state_keys(), image_key("stereo_left")):
            second.subscribe(key)
        watched = _trial(bus_rig)
        assert second.seq(image_key("stereo_left")) > 0
    finally:
        second.session.close()
    assert len(plain[0]) > 10
    for other in (recorded, watched):
        assert other[0] == plain[0]
        assert other[1] == plain[1]
        assert other[2].holders == plain[2].holders
        np.testing.assert_array_equal(other[2].T_world_needle, plain[2].T_world_needle)
        for name, T in plain[2].T_world_tool.items():
            np.testing.assert_array_equal(other[2].T_world_tool[name], T)
