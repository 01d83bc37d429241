"""`houston eval --ray`: on a local Ray cluster (a head from `ray start` plus a second node, on
loopback), the same per-trial outcomes as the local pool into the same durable results, and a
worker node killed mid-run loses no trial and counts none twice."""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from houston.server.bench.processes import is_loopback, listening
from houston.server.recordings.results import RESULTS, ResultStore

pytest.importorskip("ray")

pytestmark = pytest.mark.slow

NODE_SCRIPT = Path(__file__).with_name("ray_node.py")
ARGS = ["single", "--methods", "open_loop", "--record", "failures"]
OUTCOME = ("success", "failure_mode", "handovers", "giver_holds", "receiver_holds")
START_TIMEOUT_S = 120.0
RUN_TIMEOUT_S = 900.0
ACTOR_AT_WORK = b"TrialActor.run"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LocalCluster:
    """A Ray head started by `ray start --block` and extra nodes (`ray_node.py`), all on loopback,
    with their own token and temp folder; every process of it has the token in its environment."""

    def __init__(self) -> None:
        # A short folder: Ray's unix sockets live under it (paths are limited to ~107 bytes).
        self.temp_dir = Path(tempfile.mkdtemp(prefix="hray", dir="/tmp"))
        self.token = secrets.token_hex(16)
        port = _free_port()
        self.address = f"127.0.0.1:{port}"
        self.env = os.environ | {
            "RAY_AUTH_MODE": "token",
            "RAY_AUTH_TOKEN": self.token,
            # Ray makes a node's address the machine's network address unless the cluster is
            # single-machine; this keeps every node (and so every listener) on loopback.
            "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
            "RAY_USAGE_STATS_ENABLED": "0",
        }
        head = ["ray", "start", "--head", "--block", "--port", str(port), "--num-cpus", "1"]
        head += ["--include-dashboard=false", "--disable-usage-stats", "--temp-dir", str(self.temp_dir)]
        self.procs = [self._start(head, "Ray runtime started")]
        self.nodes: list[subprocess.Popen] = []

    def _start(self, cmd: list[str], ready: str) -> subprocess.Popen:
        proc = subprocess.Popen(
            cmd,
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        deadline = time.monotonic() + START_TIMEOUT_S
        seen = []
        assert proc.stdout is not None
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                break
            seen.append(line)
            if ready in line:
                return proc
        self._kill(proc)
        raise AssertionError(f"{cmd[:3]} did not start:\n{''.join(seen[-20:])}")

    def add_node(self, cpus: int) -> subprocess.Popen:
        node = self._start(
            [sys.executable, str(NODE_SCRIPT), self.address, str(cpus), str(self.temp_dir)], "up"
        )
        self.procs.append(node)
        self.nodes.append(node)
        return node

    @staticmethod
    def _kill(proc: subprocess.Popen) -> None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait()

    def kill_node(self, node: subprocess.Popen) -> None:
        """kill -9 of the node: its raylet, object store and workers."""
        self._kill(node)

    def running_a_trial(self, node: subprocess.Popen) -> bool:
        """Whether a worker under the node's process is inside `TrialActor.run` (Ray titles a
        worker process after the actor method it is executing)."""
        parents: dict[int, int] = {}
        titles: dict[int, bytes] = {}
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    stat = (entry / "stat").read_text()
                    titles[int(entry.name)] = (entry / "cmdline").read_bytes()
                except OSError:
                    continue
                parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
        for pid, title in titles.items():
            if ACTOR_AT_WORK in title:
                ancestor = parents.get(pid)
                while ancestor and ancestor != node.pid:
                    ancestor = parents.get(ancestor)
                if ancestor == node.pid:
                    return True
        return False

    def pids(self) -> set[int]:
        """Every process that carries this cluster's token (cluster processes and drivers)."""
        found = set()
        marker = f"RAY_AUTH_TOKEN={self.token}".encode()
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit():
                try:
                    if marker in (entry / "environ").read_bytes():
                        found.add(int(entry.name))
                except OSError:
                    continue
        return found

    def stop(self) -> None:
        for proc in reversed(self.procs):
            self._kill(proc)
        for pid in self.pids():  # workers Ray started in sessions of their own
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        shutil.rmtree(self.temp_dir, ignore_errors=True)


@pytest.fixture(scope="module")
def cluster():
    c = LocalCluster()
    try:
        c.add_node(1)
        yield c
    finally:
        c.stop()


def _eval(cluster: LocalCluster, out: Path, *extra: str) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "houston.server.cli", "eval", *ARGS, "--out", str(out), *extra]
    return subprocess.Popen(
        cmd,
        env=cluster.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _outcomes(out: Path) -> dict[str, tuple]:
    return {r["key"]: tuple(r.get(k) for k in OUTCOME) for r in ResultStore(out).records()}


def test_the_cluster_listens_on_loopback_only(cluster):
    addresses = listening(cluster.pids())
    assert addresses, "the cluster's processes should be found and listening"
    assert all(is_loopback(a) for a in addresses), addresses


def test_ray_gives_the_local_pools_outcomes_into_the_same_durable_results(cluster, tmp_path):
    configs = ["--configs", "6", "21"]  # four trials, failures among them (Open Loop misses in 6)
    local = tmp_path / "local"
    run = _eval(cluster, local, *configs, "--workers", "1")
    assert run.wait(RUN_TIMEOUT_S) == 0, run.communicate()
    on_ray = tmp_path / "ray"
    run = _eval(cluster, on_ray, *configs, "--workers", "2", "--ray", cluster.address)
    assert run.wait(RUN_TIMEOUT_S) == 0, run.communicate()

    assert _outcomes(on_ray) == _outcomes(local) and len(_outcomes(local)) == 4
    lines = (on_ray / RESULTS).read_text().splitlines()
    assert len(lines) == len({json.loads(line)["key"] for line in lines}) == 4
    failures = [r for r in ResultStore(on_ray).records() if not r["success"]]
    assert failures, "Open Loop misses in configuration 6 (both givers) at seed 0"
    for r in failures:  # their recordings come back to the driver
        assert (on_ray / r["recording"]).stat().st_size > 0
    sessions = json.loads((on_ray / "run.json").read_text())["sessions"]
    assert sessions[-1]["engine"] == f"ray {cluster.address}"


# Tries of the kill: a trial seen running on the doomed node may still end before the kill lands
# (a trial takes about a second), and then nothing is in flight to run again.
KILL_TRIES = 3


def test_a_worker_node_killed_mid_run_loses_no_trial(cluster, tmp_path):
    retried = False
    for attempt in range(KILL_TRIES):
        doomed = cluster.add_node(1)  # head, the fixture's node and this one: one actor each
        out = tmp_path / f"run{attempt}"
        configs = ["--configs", "0", "1", "2"]  # six trials: the new node's actor gets one, however late
        run = _eval(cluster, out, *configs, "--workers", "3", "--ray", cluster.address)
        deadline = time.monotonic() + RUN_TIMEOUT_S
        while not cluster.running_a_trial(doomed) and run.poll() is None:
            assert time.monotonic() < deadline, "the new node's actor never ran a trial"
            time.sleep(0.1)
        assert run.poll() is None, run.communicate()
        cluster.kill_node(doomed)
        _, err = run.communicate(timeout=RUN_TIMEOUT_S)
        assert run.returncode == 0, err
        assert "Traceback" not in err
        lines = (out / RESULTS).read_text().splitlines()
        keys = [json.loads(line)["key"] for line in lines]
        assert len(keys) == len(set(keys)) == 6  # none lost, none counted twice, whatever the kill caught
        if "running it again" in err:
            retried = True
            break
    assert retried, f"in {KILL_TRIES} kills no trial was in flight on the killed node to run again"


def test_no_cluster_is_one_line_and_exit_2(tmp_path):
    port = _free_port()
    cmd = [sys.executable, "-m", "houston.server.cli", "eval", *ARGS, "--configs", "3"]
    run = subprocess.run(
        [*cmd, "--out", str(tmp_path), "--ray", f"127.0.0.1:{port}"],
        capture_output=True,
        text=True,
        timeout=START_TIMEOUT_S,
    )
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert run.returncode == 2 and "Traceback" not in run.stderr
    assert f"127.0.0.1:{port}" in lines[-1], run.stderr
