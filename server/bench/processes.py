"""Process helpers of the benches (the fault suite, `houston bench deadlines`): `houston`
command lines, kill -9 at random moments, and what /proc says of processes: alive or not, the
processes below one, their listening sockets, resident memory; reading a child's output up to
a line.

What reads processes reads Linux's /proc. Pids are ints, times are seconds, addresses are text
("ip:port").
"""

from __future__ import annotations

import ipaddress
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

__all__ = [
    "alive",
    "child_with_arg",
    "cli",
    "descendants",
    "is_loopback",
    "kill_at_random",
    "line_with",
    "listening",
    "proc_net_ip",
    "read_until",
    "rss_mb",
]


def cli(*args: str) -> list[str]:
    """The argv that runs `houston ARGS...` with this interpreter (`python -m houston.server.cli`)."""
    return [sys.executable, "-m", "houston.server.cli", *args]


def kill_at_random(
    cmd: list[str], kills: int, rng: random.Random, ready: Callable[[], bool], window_s: float
) -> int:
    """Start `cmd` (an argv) in its own session, and once `ready()` (or after 120 s, or when it
    ends) kill -9 its process group after a uniformly random 0..`window_s` seconds drawn from
    `rng`; `kills` times in turn. Returns how many kills landed on a running process."""
    landed = 0
    for _ in range(kills):
        proc = subprocess.Popen(
            cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        deadline = time.monotonic() + 120
        while not ready() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(rng.uniform(0.0, window_s))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            landed += 1
        proc.wait()
    return landed


def alive(pid: int) -> bool:
    """Whether process `pid` exists and is not a zombie (from /proc)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def descendants(pid: int) -> set[int]:
    """`pid` and every process below it, children's children included, as a set of pids (from /proc)."""
    parents: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                parents[int(entry)] = int(
                    Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1]
                )
            except OSError:
                continue
    found, todo = {pid}, [pid]
    while todo:
        parent = todo.pop()
        children = [p for p, pp in parents.items() if pp == parent]
        found.update(children)
        todo += children
    return found


def child_with_arg(arg: str) -> int | None:
    """A process below this one with `arg` among its command line's arguments (None if none)."""
    needle = b"\0" + arg.encode() + b"\0"
    for pid in sorted(descendants(os.getpid()) - {os.getpid()}):
        try:
            if needle in b"\0" + Path(f"/proc/{pid}/cmdline").read_bytes():
                return pid
        except OSError:
            continue
    return None


def read_until(proc: subprocess.Popen, text: str, timeout_s: float) -> str:
    """The process's output (its stdout, a text pipe) up to and including the first line holding
    `text` (all of it if the process ends first; what came if `timeout_s` seconds run out; a
    line that never ends blocks past it)."""
    lines = []
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.stdout is not None:
        line = proc.stdout.readline()
        lines.append(line)
        if text in line or proc.poll() is not None:
            break
    return "".join(lines)


def line_with(proc: subprocess.Popen, text: str, timeout_s: float) -> str:
    """The first line of the process's stdout holding `text` ("" if it ended or the time ran out)."""
    last = read_until(proc, text, timeout_s).splitlines()[-1:]
    return last[0] if last and text in last[0] else ""


def listening(pids: set[int]) -> list[str]:
    """Local addresses ("ip:port", IPv6 without brackets, one per socket) of the TCP sockets in
    LISTEN that `pids` hold open (from /proc; a pid gone or not ours to read is skipped)."""
    inodes: set[str] = set()
    for pid in pids:
        try:
            for fd in os.listdir(f"/proc/{pid}/fd"):
                link = os.readlink(f"/proc/{pid}/fd/{fd}")
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if cols[3] != "0A" or cols[9] not in inodes:  # 0A: LISTEN
                continue
            address, port = cols[1].split(":")
            found.append(f"{proc_net_ip(address, width)}:{int(port, 16)}")
    return found


def is_loopback(address: str) -> bool:
    """Whether "ip:port" (as `listening` gives it) is a loopback address, IPv4-mapped included."""
    ip = ipaddress.ip_address(address.rsplit(":", 1)[0])
    mapped = ip.ipv4_mapped if isinstance(ip, ipaddress.IPv6Address) else None
    return (mapped or ip).is_loopback


def proc_net_ip(hex_address: str, width: int) -> str:
    """An address as /proc/net/tcp (width 8 hex digits) or tcp6 (width 32) writes it, in the usual
    form ("127.0.0.1", "::1")."""
    raw = bytes.fromhex(hex_address)
    if width == 8:
        return ".".join(str(b) for b in raw[::-1])
    words = [raw[i : i + 4][::-1] for i in range(0, 16, 4)]  # /proc/net/tcp6: four host-order words
    return str(ipaddress.IPv6Address(b"".join(words)))


def rss_mb() -> float:
    """This process's resident memory in MB (1e6 bytes), from /proc/self/statm."""
    pages = int(Path("/proc/self/statm").read_text().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
