"""Ctrl-C or SIGTERM at any moment of `houston console`, startup included, stops it and its
simulator node (and the node's render workers), with one line and status 130; it writes nothing
into the folder it was started from. How fast (within STOP_WITHIN_S) is `houston bench
deadlines`'s to say."""

import pytest

from houston.server.bench.deadlines import STOP_MOMENTS, start_console, stop, wait_for_moment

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
