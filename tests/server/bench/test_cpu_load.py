"""CPU hogs run for the block and are gone after it, and a hog whose starter died ends itself."""

import subprocess
import sys
import time

import pytest

from houston.server.bench.cpu_load import cpu_hogs
from houston.server.bench.processes import alive

# How long an orphaned hog may take to notice (s): it looks between bursts of a few ms; this
# is a margin a loaded machine keeps, not a figure.
HOG_EXIT_S = 30.0


def test_cpu_hogs_come_and_go():
    with cpu_hogs(2) as hogs:
        assert len(hogs) == 2 and all(hog.poll() is None for hog in hogs)
    assert all(hog.returncode is not None for hog in hogs)


def test_no_hogs_is_nothing():
    with cpu_hogs(0) as hogs:
        assert hogs == []


@pytest.mark.slow
def test_a_hog_ends_itself_when_the_process_that_started_it_is_killed():
    starter = (
        "import os, subprocess, sys\n"
        "from houston.server.bench.cpu_load import HOG_CODE\n"
        "hog = subprocess.Popen([sys.executable, '-c', HOG_CODE, str(os.getpid())])\n"
        "print(hog.pid, flush=True)\n"
        "os._exit(0)\n"
    )
    out = subprocess.run([sys.executable, "-c", starter], capture_output=True, text=True, check=True)
    hog_pid = int(out.stdout)
    deadline = time.monotonic() + HOG_EXIT_S
    while time.monotonic() < deadline and alive(hog_pid):
        time.sleep(0.05)
    assert not alive(hog_pid)
