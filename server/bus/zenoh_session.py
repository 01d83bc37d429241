"""Opening a zenoh session with safe defaults: peer mode on 127.0.0.1, scouting off.

zenoh's own defaults listen on all interfaces and scout by multicast; never ship those.
A short transport lease (1 s) makes a hung peer visible within about a second.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import zenoh

from houston.core.errors import ConfigError

__all__ = ["DEFAULT_ENDPOINT", "BusConfig", "client_bus", "node_bus", "open_session"]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


@dataclass(frozen=True)
class BusConfig:
    """Where a session listens and connects (zenoh endpoints), its lease, and a key prefix
    (a `zenoh-bridge-ros2dds` namespace, e.g. `dvrk`; empty for none)."""

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    lease_ms: int = 1000
    prefix: str = ""
    mode: str = "peer"

    def __post_init__(self) -> None:
        for endpoint in (*self.listen, *self.connect):
            if "/" not in endpoint:
                raise ConfigError(f"bus endpoint {endpoint!r} is not of the form tcp/HOST:PORT")
        if self.lease_ms < 100:
            raise ConfigError(f"bus lease_ms must be >= 100, got {self.lease_ms}")
        if self.mode not in ("peer", "client"):
            raise ConfigError(f"bus mode must be peer or client, got {self.mode!r}")
        if self.prefix.startswith("/") or self.prefix.endswith("/"):
            raise ConfigError(f"bus prefix {self.prefix!r} must not start or end with '/'")

    def key(self, name: str) -> str:
        """The key `name` under the prefix."""
        return f"{self.prefix}/{name}" if self.prefix else name

    def zenoh_config(self) -> zenoh.Config:
        """The zenoh configuration of this session."""
        config = zenoh.Config()
        settings = {
            "mode": json.dumps(self.mode),
            "scouting/multicast/enabled": "false",
            "scouting/gossip/enabled": "false",
            "listen/endpoints": json.dumps(list(self.listen)),
            "connect/endpoints": json.dumps(list(self.connect)),
            "connect/retry": "{period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2}",
            "transport/link/tx/lease": str(self.lease_ms),
            "transport/link/tx/keep_alive": "4",
        }
        for key, value in settings.items():
            config.insert_json5(key, value)
        return config


def node_bus(endpoint: str = DEFAULT_ENDPOINT, connect: tuple[str, ...] = ()) -> BusConfig:
    """The bus of a node that others connect to (the simulator): it listens on `endpoint`."""
    return BusConfig(listen=(endpoint,), connect=connect)


def client_bus(endpoint: str = DEFAULT_ENDPOINT, listen: tuple[str, ...] = (), prefix: str = "") -> BusConfig:
    """The bus of a controller that connects to a node or router at `endpoint`."""
    return BusConfig(listen=listen, connect=(endpoint,), prefix=prefix)


def open_session(config: BusConfig) -> zenoh.Session:
    """Open a zenoh session."""
    try:
        return zenoh.open(config.zenoh_config())
    except zenoh.ZError as exc:
        raise ConfigError(
            f"cannot open the bus ({', '.join(config.listen + config.connect)}): {exc}"
        ) from None
