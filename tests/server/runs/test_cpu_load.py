"""CPU hogs run for the block and are gone after it."""

from houston.server.runs.cpu_load import cpu_hogs


def test_cpu_hogs_come_and_go():
    with cpu_hogs(2) as hogs:
        assert len(hogs) == 2 and all(hog.poll() is None for hog in hogs)
    assert all(hog.returncode is not None for hog in hogs)


def test_no_hogs_is_nothing():
    with cpu_hogs(0) as hogs:
        assert hogs == []
