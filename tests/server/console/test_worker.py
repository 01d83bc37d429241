"""The control worker: one job at a time, off the caller's thread, errors reported not raised."""

import threading

import pytest

from houston.server.console.worker import Busy, ControlWorker


def test_jobs_run_on_the_worker_thread_one_at_a_time():
    done, release = [], threading.Event()
    worker = ControlWorker(lambda name, error: done.append((name, error)))
    worker.submit("slow", lambda: release.wait(5))
    assert worker.running == "slow"
    with pytest.raises(Busy, match="slow is running"):
        worker.submit("other", lambda: None)
    release.set()
    assert worker.wait_idle(5) and worker.running is None
    threads = []
    worker.submit("where", lambda: threads.append(threading.current_thread().name))
    worker.wait_idle(5)
    assert threads == ["houston-control"] and [n for n, _ in done] == ["slow", "where"]
    worker.close()


def test_a_failing_job_is_reported_and_the_worker_goes_on():
    done = []
    worker = ControlWorker(lambda name, error: done.append((name, error)))

    def boom():
        raise RuntimeError("arm fell off")

    worker.submit("boom", boom)
    worker.wait_idle(5)
    worker.submit("fine", lambda: None)
    worker.wait_idle(5)
    assert str(done[0][1]) == "arm fell off" and done[1] == ("fine", None)
    worker.close()
