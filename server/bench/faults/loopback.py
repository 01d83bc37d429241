"""The fault suite's security defaults: `houston console` and every process it starts (the
simulator node, its workers) listen, as /proc/net says, on loopback addresses only. It must
hold: something listens, and nothing on a non-loopback address."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import cli, descendants, is_loopback, listening, read_until

__all__ = ["loopback_only"]


def loopback_only() -> FaultResult:
    """`houston console` and everything it starts listen on loopback addresses only."""
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_DATA_HOME=tmp)
        proc = subprocess.Popen(
            cli("console", "--port", "0"),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
        )
        try:
            read_until(proc, "HOUSTON console on", 120)
            time.sleep(1.0)
            addresses = listening(descendants(proc.pid))
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
    loopback = [a for a in addresses if is_loopback(a)]
    return FaultResult(
        "security defaults",
        bool(addresses) and len(loopback) == len(addresses),
        {"listening": ", ".join(addresses) or "nothing", "non-loopback": str(len(addresses) - len(loopback))},
    )
