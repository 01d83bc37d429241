"""The bus client's freshness rule on a clock the test holds: a key is fresh for STALE_AFTER_S
after its last sample, and nothing is fresh while the node's liveliness token is gone."""

from types import SimpleNamespace

import pytest

from houston.server.bus import connection as connection_module
from houston.server.bus.connection import STALE_AFTER_S, BusConnection
from houston.server.bus.zenoh_session import BusConfig


class _Session:
    """The parts of a zenoh session BusConnection uses; callbacks kept for the test to call."""

    def __init__(self) -> None:
        self.callbacks: dict[str, object] = {}
        self.token_callback = None

    def liveliness(self):
        def declare_subscriber(_key, callback, history):
            self.token_callback = callback

        return SimpleNamespace(declare_subscriber=declare_subscriber)

    def declare_subscriber(self, key, callback):
        self.callbacks[key] = callback
        return SimpleNamespace(undeclare=lambda: None)


def _sample(kind=None):
    return SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda: b"x"), kind=kind)


@pytest.fixture
def clock(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(connection_module.time, "monotonic", lambda: now[0])
    return now


def test_a_key_is_fresh_until_stale_after_s_since_its_last_sample(clock):
    session = _Session()
    connection = BusConnection(session, BusConfig(), expect_sim_token=False)  # type: ignore[arg-type]
    connection.subscribe("PSM1/measured_js")
    assert not connection.fresh("PSM1/measured_js")  # nothing yet
    session.callbacks["PSM1/measured_js"](_sample())
    clock[0] += STALE_AFTER_S - 1e-3
    assert connection.fresh("PSM1/measured_js")
    clock[0] += 2e-3
    assert not connection.fresh("PSM1/measured_js")
    session.callbacks["PSM1/measured_js"](_sample())
    assert connection.fresh("PSM1/measured_js") and connection.seq("PSM1/measured_js") == 2


def test_nothing_is_fresh_without_the_nodes_liveliness_token(clock):
    import zenoh

    session = _Session()
    connection = BusConnection(session, BusConfig())  # type: ignore[arg-type]
    connection.subscribe("PSM2/measured_js")
    session.callbacks["PSM2/measured_js"](_sample())
    assert not connection.fresh("PSM2/measured_js")  # no token yet
    session.token_callback(_sample(zenoh.SampleKind.PUT))
    assert connection.fresh("PSM2/measured_js")
    session.token_callback(_sample(zenoh.SampleKind.DELETE))
    assert not connection.node_alive and not connection.fresh("PSM2/measured_js")
