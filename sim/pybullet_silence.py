"""Silence what pybullet's C code prints (build banner, argv) so CLI output stays clean."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator


@contextlib.contextmanager
def c_output_silenced() -> Iterator[None]:
    """Point file descriptors 1 and 2 at /dev/null for the duration, flushing C and Python
    buffers around it."""
    streams = []
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
            streams.append(stream.fileno())
        except (AttributeError, OSError, ValueError):
            continue
    libc = ctypes.CDLL(None)
    saved = [os.dup(fd) for fd in streams]
    try:
        with open(os.devnull, "w") as devnull:
            for fd in streams:
                os.dup2(devnull.fileno(), fd)
            try:
                yield
            finally:
                libc.fflush(None)
                for fd, copy in zip(streams, saved, strict=True):
                    os.dup2(copy, fd)
    finally:
        for copy in saved:
            os.close(copy)
