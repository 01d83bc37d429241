"""One BLAS thread in a houston process, unless the user's OPENBLAS_NUM_THREADS says otherwise,
and the processes it starts told the same."""

import json
import os
import subprocess
import sys

import pytest

PROBE = (
    "import json, os, numpy, threadpoolctl\n"
    "from houston.core.threads import one_blas_thread\n"
    "limit = one_blas_thread()\n"
    "blas = [p['num_threads'] for p in threadpoolctl.threadpool_info() if p['user_api'] == 'blas']\n"
    "child = __import__('subprocess').run([__import__('sys').executable, '-c',"
    " 'import os; print(os.environ.get(\"OPENBLAS_NUM_THREADS\"))'], capture_output=True, text=True)\n"
    "print(json.dumps([limit, blas, child.stdout.strip()]))\n"
)


@pytest.mark.parametrize(("user", "expect"), [(None, 1), ("2", 2), ("many", 1)])
def test_blas_runs_on_the_threads_asked_for_and_children_are_told(user, expect):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if user is not None:
        env["OPENBLAS_NUM_THREADS"] = user
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True)
    limit, blas, child = json.loads(out.stdout)
    assert limit == expect
    assert blas and all(n == expect for n in blas)  # numpy's BLAS is loaded and limited
    assert child == (user or "1")
