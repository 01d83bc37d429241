"""The fault suite's kill -9 of the simulator node while `houston console` runs a full handover.
It must hold: the arms read lost (DISABLED), Stop works, the console starts the node again (a
new process) and Reset carries on."""

from __future__ import annotations

import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.processes import cli, descendants, line_with

__all__ = ["kill_node_under_console", "node_pid"]


def node_pid(console_pid: int) -> int | None:
    """The simulator node below a console process (None if there is none)."""
    for pid in sorted(descendants(console_pid) - {console_pid}):
        try:
            if b"sim\0--listen" in Path(f"/proc/{pid}/cmdline").read_bytes():
                return pid
        except OSError:
            continue
    return None


def kill_node_under_console(during_handover_s: float = 3.0) -> FaultResult:
    """kill -9 of the simulator node while the console runs a full handover: the arms read lost,
    Stop works, the console starts the node again and Reset carries on."""
    from houston.server.console.driver import ConsoleClientError, ConsoleDriver

    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, XDG_DATA_HOME=tmp)
        proc = subprocess.Popen(
            cli("console", "--port", "0"),
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        figures: dict[str, str] = {}
        held = False
        try:
            ready = line_with(proc, "HOUSTON console on", 120)
            client = ConsoleDriver(ready.split(" on ", 1)[1].split()[0])
            try:
                client.click("Take control")
                client.wait_for_text("PSM2 ENABLED", timeout_s=30)
                client.click("Full handover")
                time.sleep(during_handover_s)
                node = node_pid(proc.pid)
                if node is None:
                    return FaultResult("kill -9 of the simulator node", False, {"error": "no node found"})
                os.kill(node, signal.SIGKILL)
                killed = time.monotonic()
                client.wait_for_text("DISABLED", timeout_s=10)
                figures["arms shown lost after"] = f"{time.monotonic() - killed:.2f} s"
                client.click("Stop")
                client.wait_for_text("stop requested", timeout_s=10)
                figures["stop"] = "works"
                restarted = bool(line_with(proc, "starting it again", 30))
                client.wait_for_text("PSM1 ENABLED · PSM2 ENABLED", timeout_s=60)
                figures["node back after"] = f"{time.monotonic() - killed:.1f} s"
                client.wait_for(lambda: any(m.startswith("**idle**") for m in client.markdown()), "idle", 60)
                client.set("Configuration", 3)
                client.click("Reset")
                client.wait_for_text("reset to configuration 3", timeout_s=60)
                figures["reset afterwards"] = "works"
                held = restarted and node_pid(proc.pid) not in (None, node)
            except ConsoleClientError as exc:
                figures["error"] = str(exc)
            finally:
                client.close()
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(10)
    return FaultResult("kill -9 of the simulator node", held, figures)
