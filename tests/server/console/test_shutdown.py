"""Ctrl-C or SIGTERM at any moment of `houston console`, startup included, stops it and its
simulator node (and the node's render workers), with one line and status 130; it writes nothing
into the folder it was started from. How fast (within STOP_WITHIN_S) is `houston bench
deadlines`'s to say."""

import pytest

from houston.server.bench.deadlines import STOP_MOMENTS, start_console, start_houston, stop, wait_for_moment

pytestmark = [pytest.mark.bus, pytest.mark.slow]


@pytest.mark.parametrize(("moment", "sig", "group"), STOP_MOMENTS)
def test_a_signal_at_any_moment_stops_the_console_and_its_node(tmp_path, moment, sig, group):
    proc = start_console(tmp_path)
    out = wait_for_moment(proc, moment)
    if moment == "connecting":
        assert "connecting" in out, out
    elif moment == "serving":
        assert "HOUSTON console on http://127.0.0.1:" in out, out
        assert f"demonstrations go to {tmp_path / 'data' / 'houston' / 'demos'}" in proc.stdout.readline()
    took, left = stop(proc, sig, group)
    rest = proc.stdout.read()
    assert not left, f"still running after {took:.2f} s: {left}"
    assert proc.returncode in (130, -sig), (proc.returncode, rest)
    if proc.returncode == 130:
        assert "Traceback" not in rest and "houston: interrupted" in rest, rest
    assert sorted(p.name for p in tmp_path.iterdir()) in (["data"], []), "nothing in the folder it ran from"


# Runs of the random-moment test: the console (startup, connecting, serving) and headless
# handovers (`houston grid`: 56 of them, some 0.8 s each: perception, motion, the scorer), each
# signalled once within these seconds of its start.
RANDOM_RUNS = 8
RANDOM_WITHIN_S = {"console": 6.0, "grid": 8.0}


@pytest.mark.parametrize("run", range(RANDOM_RUNS))
def test_a_signal_at_a_random_moment_is_an_interrupt(tmp_path, run):
    """Whatever the process was doing when the signal came, it ends as an interrupt: one line,
    status 130 (or the signal's own status before Python's handlers exist), no traceback, never a
    bad message or a failed step."""
    import random
    import signal
    import time

    rng = random.Random(run)
    command = ("console", "grid")[run % 2]
    sig = (signal.SIGINT, signal.SIGTERM)[(run // 2) % 2]
    proc = start_console(tmp_path) if command == "console" else start_houston(tmp_path, "grid")
    time.sleep(rng.uniform(0.0, RANDOM_WITHIN_S[command]))
    if proc.poll() is not None:
        pytest.skip(f"{command} ended before the signal (status {proc.returncode})")
    took, left = stop(proc, sig, group=bool(run % 3 == 0))
    rest = proc.stdout.read()
    assert not left, f"still running after {took:.2f} s: {left}"
    assert proc.returncode in (130, -sig), (proc.returncode, rest)
    if proc.returncode == 130:
        assert "Traceback" not in rest and "malformed" not in rest, rest
        assert rest.count("houston: interrupted") == 1 and "houston: error" not in rest, rest


def test_an_interrupt_swallowed_before_the_console_started_still_stops_it():
    """A KeyboardInterrupt that a library's bare `except:` swallowed while modules loaded is
    noted (`core.interrupts`), so the console stops as it reaches its signal handling instead of
    serving on with the interrupt lost (found by the random-moment test: 1 hang in 14 under load)."""
    import subprocess
    import sys

    code = (
        "import signal\n"
        "from houston.core.errors import Interrupted\n"
        "from houston.core.interrupts import note_interrupt\n"
        "from houston.server.console.launch import stop_on_signals\n"
        "note_interrupt(signal.SIGINT)\n"
        "try:\n"
        "    with stop_on_signals(lambda: None):\n"
        "        print('served')\n"
        "except Interrupted as exc:\n"
        "    print('interrupted:', exc)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "interrupted: stopped by SIGINT", (done.stdout, done.stderr)
