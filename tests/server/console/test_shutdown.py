"""Ctrl-C or SIGTERM at any moment of `houston console`, startup included, stops it and its
simulator node (and the node's render workers) within 2 s; it writes nothing into the folder it
was started from."""

import os
import signal
import subprocess
import sys
import time

import pytest

from houston.server.console.launch import STOP_WITHIN_S
from houston.server.runs.bench_faults import descendants

pytestmark = [pytest.mark.bus, pytest.mark.slow]


def _descendants(pid: int) -> list[int]:
    return sorted(descendants(pid) - {pid})


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _start(tmp_path):
    env = dict(os.environ, XDG_DATA_HOME=str(tmp_path / "data"))
    cmd = [sys.executable, "-m", "houston.server.cli", "console", "--port", "0"]
    return subprocess.Popen(
        cmd,
        cwd=tmp_path,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )


def _stop(proc, sig, group: bool) -> tuple[float, list[int]]:
    """Send the signal (to the whole process group, as a terminal's Ctrl-C does, if `group`);
    the seconds until the console and every process it started are gone, and those processes."""
    family = _descendants(proc.pid)
    sent = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    while any(_alive(p) for p in family) and time.monotonic() - sent < 10:
        time.sleep(0.02)
    return time.monotonic() - sent, [p for p in family if _alive(p)]


def _wait_for(proc, text: str, timeout_s: float = 120) -> str:
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        lines.append(line)
        if text in line or proc.poll() is not None:
            break
    return "".join(lines)


@pytest.mark.parametrize(
    ("moment", "sig", "group"),
    [
        ("loading", signal.SIGTERM, False),
        ("connecting", signal.SIGINT, True),
        ("serving", signal.SIGTERM, False),
        ("serving", signal.SIGINT, True),
    ],
)
def test_a_signal_at_any_moment_stops_the_console_and_its_node_within_2_s(tmp_path, moment, sig, group):
    proc = _start(tmp_path)
    if moment == "loading":
        time.sleep(1.0)
    elif moment == "connecting":
        out = _wait_for(proc, "connecting to the simulator")
        assert "connecting" in out, out
        time.sleep(0.5)
    else:
        out = _wait_for(proc, "HOUSTON console on")
        assert "HOUSTON console on http://127.0.0.1:" in out, out
        assert f"demonstrations go to {tmp_path / 'data' / 'houston' / 'demos'}" in proc.stdout.readline()
    took, left = _stop(proc, sig, group)
    rest = proc.stdout.read()
    assert took < STOP_WITHIN_S, (took, rest)
    assert not left, f"still running after {took:.2f} s: {left}"
    assert proc.returncode in (130, -sig), (proc.returncode, rest)
    if proc.returncode == 130:
        assert "Traceback" not in rest and "houston: interrupted" in rest, rest
    assert sorted(p.name for p in tmp_path.iterdir()) in (["data"], []), "nothing in the folder it ran from"
