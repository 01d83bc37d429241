"""The fault suite's bus fuzz: malformed samples (truncated or bit-flipped CDR, random bytes,
empty, huge, valid messages of the wrong type, NaN / inf / out-of-order stamps) on every command
and query key of a simulator node. It must hold: the node does not crash, keeps publishing, its
arms stay enabled, and no joint reads outside its limits."""

from __future__ import annotations

import random
import subprocess
import time

import numpy as np

from houston.core.bench import load_bench_config
from houston.core.dh import PSM_LND_DH
from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import cli

__all__ = ["fuzz_bus"]


def _fuzz_payloads(rng: random.Random, valid: list[bytes], n: int) -> list[bytes]:
    """Malformed payloads: truncated or bit-flipped valid CDR, random bytes, empty, huge, the
    valid messages of other keys (wrong types)."""
    out: list[bytes] = []
    for i in range(n):
        base = valid[i % len(valid)]
        kind = i % 6
        if kind == 0:
            out.append(base[: rng.randrange(0, max(1, len(base)))])
        elif kind == 1:
            flipped = bytearray(base)
            for _ in range(4):
                flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
            out.append(bytes(flipped))
        elif kind == 2:
            out.append(bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 300))))
        elif kind == 3:
            out.append(b"")
        elif kind == 4:
            out.append(b"\x00\x01\x00\x00" + bytes(rng.randrange(2_000_000, 4_000_000)))
        else:
            out.append(valid[(i + 1) % len(valid)])
    return out


def _valid_messages(home: np.ndarray) -> list[bytes]:
    """Valid CDR of every command type, some with NaN / inf / out-of-order stamps."""
    from houston.core.safety import JOINT_NAMES
    from houston.server.bus import ros_convert as rc
    from houston.server.bus.cdr import encode, msg_class

    nan = home.copy()
    nan[1] = np.nan
    inf = home.copy()
    inf[0] = np.inf
    T = np.eye(4)
    T[:3, 3] = (np.nan, 0.0, 0.0)
    String = msg_class("crtk_msgs/msg/StringStamped")
    return [
        encode(rc.joint_state_msg(JOINT_NAMES, nan, 5.0)),
        encode(rc.joint_state_msg(JOINT_NAMES, inf, -1.0)),
        encode(rc.joint_state_msg(("jaw",), np.array([np.nan]), 3.0)),
        encode(rc.pose_stamped_msg(T, 1e9, "world")),
        encode(String(header=rc.header(0.0), string="\x00" * 50)),
        encode(rc.image_msg(np.zeros((8, 8, 3), np.uint8), 0.0, "nowhere")),
    ]


def fuzz_bus(per_key: int, seed: int = 0) -> FaultResult:
    """`per_key` malformed samples on every command and query key of a node."""
    from houston.core.interfaces import OperatingState
    from houston.server.bus.arm import bus_arm
    from houston.server.bus.connection import BusConnection
    from houston.server.bus.keys import ARM_KEYS, SIM_KEYS, Direction
    from houston.server.bus.local_rig import free_local_port
    from houston.server.bus.sim_control import BusSimControl
    from houston.server.bus.zenoh_session import client_bus, open_session

    endpoint = f"tcp/127.0.0.1:{free_local_port()}"
    node = subprocess.Popen(
        cli("sim", "--listen", endpoint, "--camera-scale", "0.2"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    bench = load_bench_config()
    bus = client_bus(endpoint)
    session = open_session(bus)
    rng = random.Random(seed)
    lower = np.array([j.lower for j in PSM_LND_DH]) - 1e-6
    upper = np.array([j.upper for j in PSM_LND_DH]) + 1e-6
    outside = sent = 0
    try:
        connection = BusConnection(session, bus)
        arms = {name: bus_arm(connection, name, bench) for name in ("PSM1", "PSM2")}
        if not all(arm.wait_connected(60) for arm in arms.values()):
            return FaultResult("bus fuzz", False, {"error": "the node did not come up"})
        valid = _valid_messages(arms["PSM1"].measured_jp())
        keys = [k.for_arm(a) for a in arms for k in ARM_KEYS if k.direction is Direction.TO_ROBOT]
        queries = [k.name for k in SIM_KEYS]
        t0 = time.monotonic()
        for key in keys + queries:
            for payload in _fuzz_payloads(rng, valid, per_key):
                if key in queries:
                    for _ in session.get(bus.key(key), payload=payload, timeout=2.0):
                        pass
                else:
                    session.put(bus.key(key), payload)
                sent += 1
                if sent % 200 == 0:
                    q = [arm.measured_jp() for arm in arms.values()]
                    outside += sum(bool(np.any((v < lower) | (v > upper))) for v in q)
        time.sleep(1.0)
        alive = node.poll() is None
        publishing = all(connection.fresh(f"{a}/measured_js") for a in arms)
        enabled = all(arm.operating_state() is OperatingState.ENABLED for arm in arms.values())
        sim = BusSimControl(connection, list(arms.values()))
        dropped = sum(d for _, d in sim.diagnostics().values()) if alive else 0
        wall = time.monotonic() - t0
    finally:
        session.close()
        node.kill()
        node.wait()
    return FaultResult(
        "bus fuzz",
        alive and publishing and enabled and outside == 0,
        {
            "samples": f"{sent} on {len(keys) + len(queries)} keys",
            "node crashes": str(0 if alive else 1),
            "still publishing": str(publishing),
            "joints outside limits": str(outside),
            "commands dropped": str(dropped),
            "wall": f"{wall:.0f} s",
        },
    )
