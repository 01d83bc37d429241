"""CPU-bound processes to run a bench beside, as a busy lab PC would have them."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager

# The most CPU hogs a bench takes (`--hogs`).
MAX_HOGS = 16


@contextmanager
def cpu_hogs(count: int) -> Iterator[list[subprocess.Popen]]:
    """`count` CPU-bound processes (busy loops) for the duration; yields them. Each is killed and
    reaped on the way out."""
    hogs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(count)]
    try:
        yield hogs
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()
