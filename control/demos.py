"""Grasp demonstrations: one append-only, crash-safe dataset of labelled ego-centric crops.

```
DIR/
  manifest.jsonl     one JSON object per labelled crop, appended after its image is written
  crops/000042.png   the crop (RGB)
```

A line holds `id`, `arm` (PSM1/PSM2), `axis` (x/y), `label` (+1: the arm should move +axis;
-1: -axis), `source` (`auto`: stepped offsets from a correct grasp position; `operator`: an
arrow press on a perturbed start), `crop`, and for auto samples `offset_mm` (the true offset
that the label undoes). A kill mid-write loses at most the sample being written.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.control.crops import AXES, CROPS, ego_crop
from houston.control.errors import ConfigError
from houston.control.interfaces import Arm, Camera
from houston.control.records import JsonlManifest, RecordError, write_png
from houston.control.transforms import make_T

MANIFEST = "manifest.jsonl"


class DemoDataset:
    """Read and append labelled crops."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        (self.root / "crops").mkdir(parents=True, exist_ok=True)
        self._manifest = JsonlManifest(self.root / MANIFEST)
        self._next = 1 + max((int(e["id"]) for e in self.entries()), default=-1)

    def entries(self) -> list[dict[str, Any]]:
        """Complete samples."""
        return [e for e in self._manifest.entries() if (self.root / e.get("crop", "")).is_file()]

    def append(self, arm: str, axis: str, crop: np.ndarray, label: int, source: str, **meta: Any) -> int:
        """Store one labelled crop; returns its id."""
        if axis not in AXES or label not in (-1, 1):
            raise ConfigError(f"demo: axis must be x or y and label +1 or -1, got {axis!r}, {label!r}")
        sample_id = self._next
        name = f"crops/{sample_id:06d}.png"
        write_png(self.root / name, cv2.cvtColor(crop, cv2.COLOR_RGB2BGR))
        self._manifest.append(
            dict(meta, id=sample_id, arm=arm, axis=axis, label=int(label), source=source, crop=name)
        )
        self._next += 1
        return sample_id

    def undo_last(self) -> dict[str, Any] | None:
        """Remove the newest sample (for the operator's undo); returns it."""
        entries = self.entries()
        if not entries:
            return None
        last = entries[-1]
        self._manifest.rewrite([e for e in self._manifest.entries() if e["id"] != last["id"]])
        return last

    def load(self, arm: str, axis: str) -> tuple[list[np.ndarray], np.ndarray]:
        """Crops and labels (+1/-1) for one arm and axis."""
        crops, labels = [], []
        for e in self.entries():
            if e["arm"] == arm and e["axis"] == axis:
                image = cv2.imread(str(self.root / e["crop"]), cv2.IMREAD_COLOR)
                if image is None:
                    raise RecordError(f"cannot read {self.root / e['crop']}")
                crops.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
                labels.append(int(e["label"]))
        return crops, np.array(labels)


def axis_vector(axis: str) -> np.ndarray:
    """World unit vector of an axis."""
    return np.array([1.0, 0.0, 0.0]) if axis == "x" else np.array([0.0, 1.0, 0.0])


def translate(arm: Arm, delta_world: np.ndarray, timeout_s: float = 5.0) -> bool:
    """Move the tool by a world translation (m) from where the encoders say it is."""
    result = arm.move_cp(make_T(p=delta_world) @ arm.measured_cp())
    if result.accepted:
        arm.wait(timeout_s)
    return result.accepted


@dataclass
class OperatorLabeller:
    """The operator's arrow presses on a perturbed start: each press moves the grasping arm one
    step along an axis and records the crop seen before the move with that direction."""

    dataset: DemoDataset
    arm: Arm
    cameras: dict[str, Camera]
    step_m: float = 0.001
    grip_depth_m: float = 0.006

    def press(self, axis: str, direction: int) -> int:
        """Label the current view `direction` (+1/-1) along `axis`, then move; the sample id."""
        if axis not in AXES or direction not in (-1, 1):
            raise ConfigError(
                f"arrow: axis must be x or y and direction +1 or -1, got {axis!r}, {direction!r}"
            )
        spec = CROPS[axis]
        crop = ego_crop(self.cameras[spec.camera], self.arm, spec, self.grip_depth_m)
        sample_id = self.dataset.append(self.arm.name, axis, crop, direction, "operator")
        translate(self.arm, direction * self.step_m * axis_vector(axis))
        return sample_id

    def undo(self) -> dict[str, Any] | None:
        """Forget the last label (the arm stays where it is)."""
        return self.dataset.undo_last()


def auto_offsets(
    dataset: DemoDataset,
    arm: Arm,
    cameras: dict[str, Camera],
    true_offset: Callable[[str], float],
    offsets_mm: tuple[float, ...] = (-4.0, -3.0, -2.0, -1.2, -0.6, 0.6, 1.2, 2.0, 3.0, 4.0),
    grip_depth_m: float = 0.006,
    **meta: Any,
) -> int:
    """From a correct grasp position, step through offsets along x and y and label each crop by
    the direction that undoes the offset. `true_offset(axis)` says how far (m) the jaws really
    are from the correct position (ground truth in the simulator; zero by construction when an
    operator placed the arm on a real robot). Returns the number of samples stored."""
    stored = 0
    for axis in AXES:
        spec = CROPS[axis]
        for offset in offsets_mm:
            translate(arm, offset * 1e-3 * axis_vector(axis))
            actual = true_offset(axis)
            if abs(actual) > 2e-4:
                crop = ego_crop(cameras[spec.camera], arm, spec, grip_depth_m)
                dataset.append(
                    arm.name, axis, crop, -int(np.sign(actual)), "auto", offset_mm=actual * 1e3, **meta
                )
                stored += 1
            translate(arm, -offset * 1e-3 * axis_vector(axis))
    return stored
