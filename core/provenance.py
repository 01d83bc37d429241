"""Which source a figure or a file was made from: the git commit of this checkout."""

from __future__ import annotations

import subprocess
from pathlib import Path

__all__ = ["UNKNOWN_COMMIT", "source_commit"]

UNKNOWN_COMMIT = "unknown"  # an installed copy, or no git: no commit to name
_SOURCE_ROOT = Path(__file__).resolve().parents[1]


def source_commit(short: bool = False) -> str:
    """The commit HEAD of the checkout this package runs from (`short`: 7 hex digits), or
    UNKNOWN_COMMIT where it is not a git checkout."""
    words = ["git", "-C", str(_SOURCE_ROOT), "rev-parse", *(["--short=7"] if short else []), "HEAD"]
    try:
        return subprocess.run(words, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return UNKNOWN_COMMIT
