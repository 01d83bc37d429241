"""The on-disk format of segmentation data: PNG images plus one append-only JSON-lines manifest.

```
DIR/
  manifest.jsonl        one JSON object per sample, appended after its images are written
  left/000042.png       left window, RGB
  right/000042.png      right window, RGB (same rows; shifted by the needle's disparity)
  left_mask/000042.png  needle mask of the left window, 0 or 255
  right_mask/000042.png
```

A manifest line holds `id`, `kind` (`floating` or `in_gripper`), the four file names,
`left_info` / `right_info` (width, height, K (3x3), P (3x4) of each *window*, ROS convention:
the window's principal point is already shifted, so each pair is a rectified stereo pair in its
own right), `T_left_needle` (4x4, needle frame in the left optical frame, metres),
`radius_m`, `wire_diameter_m`, `arc_rad`, and for in-gripper samples `gripper_left`
(true tool position in the left optical frame, m). A kill mid-write loses at most the sample
being written: its line is either absent or truncated, and truncated lines are skipped.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.records import JsonlManifest, read_jsonl, write_png

__all__ = [
    "FOLDERS",
    "MANIFEST",
    "DatasetError",
    "DatasetWriter",
    "Sample",
    "load_dataset",
    "load_sample",
    "read_manifest",
]

MANIFEST = "manifest.jsonl"
FOLDERS = ("left", "right", "left_mask", "right_mask")


class DatasetError(HoustonError):
    """A dataset on disk is missing or unreadable."""


@dataclass(frozen=True)
class Sample:
    """One stereo pair with masks (H, W, 3) uint8 / (H, W) bool and its manifest entry."""

    left: np.ndarray
    right: np.ndarray
    left_mask: np.ndarray
    right_mask: np.ndarray
    entry: dict[str, Any]

    @property
    def left_info(self) -> CameraInfo:
        return CameraInfo.from_json(self.entry["left_info"], "left")

    @property
    def right_info(self) -> CameraInfo:
        return CameraInfo.from_json(self.entry["right_info"], "right")


def read_manifest(root: Path) -> list[dict[str, Any]]:
    """Complete entries of a dataset, in order; a truncated last line is skipped."""
    root = Path(root)
    return [e for e in read_jsonl(root / MANIFEST) if all((root / e.get(f, "")).is_file() for f in FOLDERS)]


class DatasetWriter:
    """Appends samples to a dataset directory (created if missing)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        for folder in FOLDERS:
            (self.root / folder).mkdir(parents=True, exist_ok=True)
        self._manifest = JsonlManifest(self.root / MANIFEST)

    def done_ids(self) -> set[int]:
        """Ids already stored completely."""
        return {int(e["id"]) for e in read_manifest(self.root)}

    def append(
        self,
        sample_id: int,
        left: np.ndarray,
        right: np.ndarray,
        left_mask: np.ndarray,
        right_mask: np.ndarray,
        entry: dict[str, Any],
    ) -> None:
        """Write one sample's images, then its manifest line (flushed to disk)."""
        name = f"{sample_id:06d}.png"
        images = {
            "left": cv2.cvtColor(left, cv2.COLOR_RGB2BGR),
            "right": cv2.cvtColor(right, cv2.COLOR_RGB2BGR),
            "left_mask": left_mask.astype(np.uint8) * 255,
            "right_mask": right_mask.astype(np.uint8) * 255,
        }
        record = dict(entry, id=sample_id)
        for folder, image in images.items():
            write_png(self.root / folder / name, image)
            record[folder] = f"{folder}/{name}"
        self._manifest.append(record)

    def remove(self, sample_id: int) -> None:
        """Take sample `sample_id` out of the manifest (atomically; its images stay, unread)."""
        self._manifest.rewrite([e for e in self._manifest.entries() if int(e.get("id", -1)) != sample_id])


def load_sample(root: Path, entry: dict[str, Any]) -> Sample:
    """Read one sample's images."""
    root = Path(root)

    def rgb(name: str) -> np.ndarray:
        image = cv2.imread(str(root / entry[name]), cv2.IMREAD_COLOR)
        if image is None:
            raise DatasetError(f"cannot read {root / entry[name]}")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    def mask(name: str) -> np.ndarray:
        image = cv2.imread(str(root / entry[name]), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise DatasetError(f"cannot read {root / entry[name]}")
        return image > 127

    return Sample(rgb("left"), rgb("right"), mask("left_mask"), mask("right_mask"), entry)


def load_dataset(root: Path) -> list[Sample]:
    """Every complete sample of a dataset; DatasetError if there is none."""
    entries = read_manifest(Path(root))
    if not entries:
        raise DatasetError(f"no samples in {root} (expected {MANIFEST}; run `houston datagen`)")
    return [load_sample(Path(root), e) for e in entries]
