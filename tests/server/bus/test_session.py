"""Bus session defaults: loopback, no scouting, explicit endpoints, short lease."""

import json

import pytest

from houston.core.errors import ConfigError
from houston.server.bus.zenoh_session import DEFAULT_ENDPOINT, BusConfig, client_bus, node_bus


def test_defaults_are_loopback_peer_without_scouting():
    assert DEFAULT_ENDPOINT.startswith("tcp/127.0.0.1:")
    config = node_bus().zenoh_config()
    assert json.loads(config.get_json("mode")) == "peer"
    assert json.loads(config.get_json("scouting/multicast/enabled")) is False
    assert json.loads(config.get_json("scouting/gossip/enabled")) is False
    assert json.loads(config.get_json("listen/endpoints")) == [DEFAULT_ENDPOINT]
    assert json.loads(client_bus().zenoh_config().get_json("connect/endpoints")) == [DEFAULT_ENDPOINT]


def test_prefix_and_bad_values():
    assert BusConfig(prefix="dvrk").key("PSM1/measured_js") == "dvrk/PSM1/measured_js"
    with pytest.raises(ConfigError, match="not of the form"):
        BusConfig(listen=("127.0.0.1:7447",))
    with pytest.raises(ConfigError, match="lease_ms"):
        BusConfig(lease_ms=5)
