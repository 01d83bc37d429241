"""`houston robot`: is a dVRK (or a simulator node) on the bus, and what does it report?"""

from __future__ import annotations

import time

from houston.core.bench import ARM_NAMES, BenchConfig
from houston.core.interfaces import OperatingState
from houston.server.bus.arm import bus_arm
from houston.server.bus.connection import BusConnection
from houston.server.bus.keys import CAMERA_TOPICS, MEASURED_JS, info_key
from houston.server.bus.zenoh_session import BusConfig, open_session

__all__ = ["check_robot"]


def check_robot(bus: BusConfig, bench: BenchConfig, timeout_s: float) -> tuple[list[str], bool]:
    """Lines describing each arm and camera topic, and whether at least one arm answered."""
    session = open_session(bus)
    try:
        connection = BusConnection(session, bus, expect_sim_token=False)
        arms = [bus_arm(connection, name, bench) for name in ARM_NAMES]
        for camera in CAMERA_TOPICS:
            connection.subscribe(info_key(camera))
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not all(connection.fresh(MEASURED_JS.for_arm(a.name)) for a in arms):
            time.sleep(0.05)
        info_end = min(end, time.monotonic() + 1.5)  # camera_info comes at about 1 Hz
        while time.monotonic() < info_end and not all(
            connection.latest(info_key(camera)) is not None for camera in CAMERA_TOPICS
        ):
            time.sleep(0.05)
        lines, any_arm = (
            [f"bus: {', '.join(bus.connect + bus.listen)} prefix {bus.prefix or '(none)'}"],
            False,
        )
        for arm in arms:
            state = arm.operating_state()
            key = MEASURED_JS.for_arm(arm.name)
            if state is OperatingState.DISABLED and connection.latest(key) is None:
                lines.append(f"{arm.name}: no {key} within {timeout_s:.1f} s")
                continue
            any_arm = True
            p = arm.measured_cp()[:3, 3]
            lines.append(
                f"{arm.name}: {state.value}, tool at ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f}) m, "
                f"jaw {arm.jaw_measured():+.3f} rad"
            )
        for camera in CAMERA_TOPICS:
            seen = connection.latest(info_key(camera)) is not None
            lines.append(f"{info_key(camera)}: {'flowing' if seen else 'not seen'}")
        return lines, any_arm
    finally:
        session.close()
