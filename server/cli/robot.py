"""Commands about the bus and a real dVRK: `robot` (check what answers on the bus) and `keys` (the
table of every bus key)."""

from __future__ import annotations

from dataclasses import dataclass

from houston.core.bench import load_bench_config
from houston.core.errors import BusUnavailable
from houston.server.bus.keys import key_table_markdown
from houston.server.bus.zenoh_session import DEFAULT_ENDPOINT, client_bus
from houston.server.cli.options import BenchFile, check_endpoint, positive

__all__ = ["Keys", "Robot"]


@dataclass(frozen=True)
class Robot:
    """Check a dVRK (through zenoh-bridge-ros2dds) or a simulator node on the bus: print each
    arm's state and tool position, and which camera topics are flowing."""

    connect: str = DEFAULT_ENDPOINT
    """endpoint of the bridge or the simulator node, tcp/HOST:PORT"""
    prefix: str = ""
    """key prefix, the bridge's namespace without '/' at either end (e.g. dvrk); empty: none"""
    timeout_s: float = 5.0
    """seconds to wait for the arms, > 0"""
    bench: BenchFile = None

    def __post_init__(self) -> None:
        check_endpoint("connect", self.connect)
        positive("timeout-s", self.timeout_s)

    def run(self) -> None:
        from houston.server.bus.robot_check import check_robot

        bus = client_bus(self.connect, prefix=self.prefix)
        lines, ok = check_robot(bus, load_bench_config(self.bench), self.timeout_s)
        for line in lines:
            print(line)
        if not ok:
            raise BusUnavailable("no arm answered on the bus; see the README's 'Real robot' steps")


@dataclass(frozen=True)
class Keys:
    """Print the table of every bus key: name, ROS 2 type, direction, rate."""

    def run(self) -> None:
        print(key_table_markdown())
