"""CPU-bound processes to run a bench beside, as a busy lab PC would have them."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["HOG_CODE", "HOG_START_S", "MAX_HOGS", "cpu_hogs"]

# The most CPU hogs a bench takes (`--hogs`).
MAX_HOGS = 16

# A hog: a busy loop that ends itself once the process that started it (argv[1]) is gone, so a
# bench killed mid-run leaves no hog behind.
HOG_CODE = "import os, sys\nwhile os.getppid() == int(sys.argv[1]):\n    for _ in range(10**6): pass"

# What the hogs get to start spinning before the block runs (s).
HOG_START_S = 0.2


@contextmanager
def cpu_hogs(count: int) -> Iterator[list[subprocess.Popen]]:
    """`count` CPU-bound processes (one core each) for as long as the block runs (or the process
    that started them lives); yields them. Each is killed and reaped on the way out."""
    hogs = [subprocess.Popen([sys.executable, "-c", HOG_CODE, str(os.getpid())]) for _ in range(count)]
    try:
        if hogs:
            time.sleep(HOG_START_S)
        yield hogs
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
