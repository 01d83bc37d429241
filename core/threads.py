"""How many threads numpy's BLAS may use in a houston process: one (unless the user's
OPENBLAS_NUM_THREADS says otherwise). The simulator, the ray caster, the controller and
perception multiply small matrices, where a second BLAS thread gives nothing; beside other
processes (evaluation workers, render workers, collectors side by side) BLAS threads waiting
for a core made a culling product of 12 x 60 000 rays take 20-30 ms instead of 0.35 ms and a
lab trial 11-12 s instead of 5 s (docs/calibration.md, "One BLAS thread")."""

from __future__ import annotations

import os

__all__ = ["BLAS_THREADS_VAR", "one_blas_thread"]

BLAS_THREADS_VAR = "OPENBLAS_NUM_THREADS"


def one_blas_thread() -> int:
    """Limit numpy's BLAS to OPENBLAS_NUM_THREADS threads (set to 1 where unset, so the
    processes this one starts read it too) from now on; the limit."""
    from threadpoolctl import threadpool_limits

    os.environ.setdefault(BLAS_THREADS_VAR, "1")
    try:
        limit = max(1, int(os.environ[BLAS_THREADS_VAR]))
    except ValueError:
        limit = 1
    threadpool_limits(limits=limit, user_api="blas")
    return limit
