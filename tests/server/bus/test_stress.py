"""Under load: a full handover over the bus, with two CPU-bound processes on the machine, succeeds
as it does in process, and no arm is ever reported DISABLED (the node never stalls)."""

import subprocess
import sys
import threading
import time

import pytest

from houston.core.bench import load_bench_config
from houston.core.interfaces import OperatingState
from houston.server.console.launch import connect_bus_rig, free_local_port, start_sim_node
from houston.server.console.session import ConsoleConfig, ConsoleSession
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

pytestmark = pytest.mark.bus

# Configurations HOUSTON hands over in process; over the bus under load it must too. Encoder
# noise is drawn per published sample, so one run may miss where another grasps (about one in
# ten): the test asks for a success in one of them on each side, every outcome a verdict that is
# the truth.
CONFIG_IDS = (5, 12, 20)


def _handover(rig, demos, config_id: int) -> tuple[str, tuple[str, ...]]:
    """The console's outcome line and who truly holds the needle after it."""
    session = ConsoleSession(rig, ConsoleConfig(demos=demos))
    try:
        session.reset(config_id)
        assert session.worker.wait_idle(120)
        session.handover()
        assert session.worker.wait_idle(300)
        return session.status().message, tuple(rig.sim.ground_truth().holders)
    finally:
        session.close()


def test_a_full_handover_over_the_bus_under_two_cpu_hogs_matches_in_process(tmp_path):
    bench = load_bench_config()
    local_rig = sim_rig(SimWorld(bench))
    local = [_handover(local_rig, tmp_path / "local", c) for c in CONFIG_IDS[:2]]
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = start_sim_node(endpoint)
    bus_rig = None
    states: list[tuple[str, OperatingState]] = []
    done = threading.Event()
    try:
        bus_rig = connect_bus_rig(endpoint, bench, simulator=True, node=node)
        arms = bus_rig.rig.arms

        def watch() -> None:
            while not done.is_set():
                states.extend((name, arm.operating_state()) for name, arm in arms.items())
                time.sleep(0.01)

        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
        remote = []
        for config_id in CONFIG_IDS:
            remote.append(_handover(bus_rig.rig, tmp_path / "bus", config_id))
            if remote[-1][0] == "handover 1/1: done":
                break
        done.set()
        watcher.join(5)
    finally:
        done.set()
        for hog in hogs:
            hog.kill()
        if bus_rig is not None:
            bus_rig.close()
        elif node.poll() is None:
            node.kill()
    assert any(outcome == ("handover 1/1: done", ("PSM2",)) for outcome in local), local
    assert any(message == "handover 1/1: done" for message, _ in remote), remote
    for message, holders in remote:
        assert message.startswith("handover 1/1: ") and ("done" in message) == (holders == ("PSM2",)), remote
    assert len(states) > 500
    disabled = [s for s in states if s[1] is not OperatingState.ENABLED]
    assert not disabled, disabled[:5]
