"""Append-only records on disk: files first, then one JSON line per record, flushed to disk.

A writer killed mid-record loses at most that record: its line is absent or truncated, and a
truncated last line is dropped when the store is reopened. Earlier records are never touched.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError

__all__ = ["JsonlManifest", "RecordError", "read_jsonl", "write_atomically", "write_png"]

log = logging.getLogger(__name__)


class RecordError(HoustonError):
    """A record store on disk cannot be read or written."""


def write_atomically(path: Path, data: bytes | str) -> None:
    """Write a file whole or not at all: a temporary file of this process beside it, then a
    rename (a reader, or another process writing the same file, never sees it half written)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    if isinstance(data, str):
        tmp.write_text(data)
    else:
        tmp.write_bytes(data)
    os.replace(tmp, path)


def write_png(path: Path, image: np.ndarray) -> None:
    """Write a PNG atomically (a temporary file of this process, then a rename), as
    `write_atomically` writes any file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial.png")
    if not cv2.imwrite(str(tmp), image):
        raise RecordError(f"cannot write {path}")
    os.replace(tmp, path)


def read_jsonl(path: Path, required: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Every complete JSON object line of a manifest that has the `required` keys (missing file:
    none). Damaged lines (not UTF-8, not JSON, not an object, a required key missing) are skipped
    and reported in one warning naming the file and the lines."""
    path = Path(path)
    if not path.exists():
        return []
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise RecordError(f"cannot read {path}: {exc.strerror or exc}") from None
    out, damaged = [], []
    for number, raw in enumerate(data.splitlines(), start=1):
        if not raw.strip():
            continue
        try:
            entry = json.loads(raw.decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError):
            damaged.append(number)
            continue
        if not isinstance(entry, dict) or any(k not in entry for k in required):
            damaged.append(number)
            continue
        out.append(entry)
    if damaged:
        shown = ", ".join(map(str, damaged[:10])) + (" ..." if len(damaged) > 10 else "")
        log.warning("%s: skipped %d damaged line(s): %s", path, len(damaged), shown)
    return out


class JsonlManifest:
    """The manifest of a record store; repaired on opening, appended with fsync."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                self.path.write_bytes(data[: data.rfind(b"\n") + 1])

    def entries(self, required: tuple[str, ...] = ()) -> list[dict[str, Any]]:
        """Complete entries with the `required` keys, in order (damaged lines reported, skipped)."""
        return read_jsonl(self.path, required)

    def rewrite(self, entries: list[dict[str, Any]]) -> None:
        """Replace the manifest with `entries` atomically (temporary file, then rename)."""
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text("".join(json.dumps(e) + "\n" for e in entries))
        os.replace(tmp, self.path)

    def append(self, entry: dict[str, Any]) -> None:
        """Append one entry and force it to disk."""
        with open(self.path, "a") as f:
            f.write(json.dumps(entry) + "\n")
            f.flush()
            os.fsync(f.fileno())
