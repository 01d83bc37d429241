"""`houston console` end to end: it starts the simulator node, serves the page on loopback,
a scripted browser resets and acquires over the bus, and SIGTERM (as Ctrl-C) takes both down."""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

from houston.server.console.driver import ConsoleDriver
from tests.conftest import free_port

pytestmark = [pytest.mark.bus, pytest.mark.slow]


def _pids_with(text):
    """Processes whose command line contains `text` (from /proc, no procps needed)."""
    pids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/cmdline", "rb") as f:
                    if text in f.read().replace(b"\0", b" ").decode(errors="replace"):
                        pids.append(int(entry))
            except OSError:
                continue
    return pids


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_the_console_command_brings_up_the_simulator_and_the_page(tmp_path):
    port = free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "houston.server.cli",
            "console",
            "--port",
            str(port),
            "--method",
            "open_loop",
            "--demos",
            str(tmp_path / "demos"),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        cwd=tmp_path,
    )
    lines = []
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            lines.append(line)
            if "HOUSTON console on" in line or proc.poll() is not None:
                break
        assert f"http://127.0.0.1:{port}" in "".join(lines), "".join(lines)
        endpoint = re.search(r"on (tcp/\S+) \.\.\.", "".join(lines)).group(1)
        node_pids = _pids_with(f"sim --listen {endpoint}")
        assert node_pids, "the simulator node should be running"
        client = ConsoleDriver(f"http://127.0.0.1:{port}")
        try:
            client.click("Take control")
            client.wait_for_text("control: browser")
            client.set("Configuration", 15)
            client.click("Reset")
            client.wait_for_text("configuration 15", timeout_s=60)
            client.click("Acquire")
            client.wait_for_text("acquire: done", timeout_s=180)
        finally:
            client.close()
        drive = subprocess.run(
            [
                sys.executable,
                "-m",
                "houston.server.cli",
                "drive",
                "present",
                "--url",
                f"http://127.0.0.1:{port}",
            ],
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert drive.returncode == 0 and "present: **idle**" in drive.stdout, drive.stdout + drive.stderr
    finally:
        proc.send_signal(signal.SIGTERM)  # a process manager stops it the same way as Ctrl-C
        proc.wait(30)
    time.sleep(1.0)
    assert not any(_alive(pid) for pid in node_pids)
