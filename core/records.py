"""Append-only records on disk: files first, then one JSON line per record, flushed to disk.

A writer killed mid-record loses at most that record: its line is absent or truncated, and a
truncated last line is dropped when the store is reopened. Earlier records are never touched.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError


class RecordError(HoustonError):
    """A record store on disk cannot be read or written."""


def write_png(path: Path, image: np.ndarray) -> None:
    """Write a PNG atomically (temporary file, then rename)."""
    tmp = path.with_suffix(".tmp.png")
    if not cv2.imwrite(str(tmp), image):
        raise RecordError(f"cannot write {path}")
    os.replace(tmp, path)


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Every complete JSON line of a manifest (missing file: none)."""
    if not Path(path).exists():
        return []
    out = []
    for line in Path(path).read_text().splitlines():
        try:
            out.append(json.loads(line))
        except json.JSONDecodeError:
            continue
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

    def entries(self) -> list[dict[str, Any]]:
        """Complete entries, in order."""
        return read_jsonl(self.path)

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
