"""Grasp demonstrations: one append-only, crash-safe dataset of labelled ego-centric crops.

```
DIR/
  manifest.jsonl     one JSON object per labelled crop, appended after its image is written
  crops/000042.png   the crop (RGB)
  collect.json       the `houston collect` command and offset settings that made them
```

A line holds `id`, `arm` (PSM1/PSM2), `axis` (x/y), `label` (+1: the arm should move +axis;
-1: -axis), `source` (`auto`: stepped offsets from a correct grasp position; `operator`: an
arrow press on a perturbed start), `crop`, and for auto samples `offset_mm` (the offset that
the label undoes: along the axis, across the wire where its direction was given; the true one,
or with `supervision` `self` the one the robot's own probing of the wire measured),
`placement` (samples of one placement share it) and the demonstration's `demo` and
`config_id`. A kill mid-write loses at most the sample being written.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.control.crops import AXES, CROPS, crop_roi, ego_crop, jaw_point
from houston.core.errors import ConfigError
from houston.core.interfaces import Arm, Camera
from houston.core.records import JsonlManifest, RecordError, write_png
from houston.core.transforms import make_T, rot_z

__all__ = [
    "COLLECT_MANIFEST",
    "FAR_OFFSET_MM",
    "MANIFEST",
    "MAX_AFTER_HANDOVERS",
    "DemoDataset",
    "OffsetConfig",
    "OperatorLabeller",
    "auto_offsets",
    "axis_vector",
    "translate",
]

MANIFEST = "manifest.jsonl"
COLLECT_MANIFEST = "collect.json"  # how `houston collect` made the samples, if it did
MAX_AFTER_HANDOVERS = 5
"""The most handovers a collected demonstration may start after (`houston collect --after-handovers`)."""
FAR_OFFSET_MM = 1.0
"""Offsets across the wire (mm) from which a policy's vote is judged on its own (held-out accuracy
in training, `houston bench grasp`): near the goal either answer moves the jaws under the 0.2 mm
stop, farther a wrong vote walks them away from the wire."""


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

    def read_crop(self, entry: dict[str, Any]) -> np.ndarray:
        """The (H, W, 3) RGB crop of a sample."""
        image = cv2.imread(str(self.root / entry["crop"]), cv2.IMREAD_COLOR)
        if image is None:
            raise RecordError(f"cannot read {self.root / entry['crop']}")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)

    def load(self, arm: str, axis: str) -> tuple[list[np.ndarray], np.ndarray]:
        """Crops and labels (+1/-1) for one arm and axis."""
        entries = [e for e in self.entries() if e["arm"] == arm and e["axis"] == axis]
        return [self.read_crop(e) for e in entries], np.array([int(e["label"]) for e in entries])

    def pairs(self, arm: str) -> list[tuple[dict[str, Any], dict[str, Any]]]:
        """(x sample, y sample) of the same placement, for the Shared (x,y) baseline."""
        by_placement: dict[tuple, dict[str, dict[str, Any]]] = {}
        for e in self.entries():
            if e["arm"] == arm and "placement" in e:
                key = (e.get("demo"), e.get("config_id"), e["placement"])
                by_placement.setdefault(key, {})[e["axis"]] = e
        return [(p["x"], p["y"]) for p in by_placement.values() if len(p) == 2]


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
    cameras: Mapping[str, Camera]
    step_m: float = 0.001

    def press(self, axis: str, direction: int) -> int:
        """Label the current view `direction` (+1/-1) along `axis`, then move; the sample id."""
        if axis not in AXES or direction not in (-1, 1):
            raise ConfigError(
                f"arrow: axis must be x or y and direction +1 or -1, got {axis!r}, {direction!r}"
            )
        spec = CROPS[axis]
        crop = ego_crop(self.cameras[spec.camera], self.arm, spec)
        sample_id = self.dataset.append(self.arm.name, axis, crop, direction, "operator")
        translate(self.arm, direction * self.step_m * axis_vector(axis))
        return sample_id

    def undo(self) -> dict[str, Any] | None:
        """Forget the last label (the arm stays where it is)."""
        return self.dataset.undo_last()


@dataclass(frozen=True)
class OffsetConfig:
    """Automatic-offset demonstrations: placements per demonstration; offsets (mm) drawn half
    from +-max_offset_mm and half from +-near_offset_mm (where precision matters), with a height
    wobble of +-height_mm (the arm's own height error at the grasp reaches +-4.5 mm, and the
    policy must judge x and y whatever the jaws' height in the crop); the crop is centred, as in
    the trials, on where the encoders put the jaws, shifted by up to +-window_shift_mm so that
    neither the jaws' nor the wire's place in the crop gives the label away, only the jaws
    relative to the wire; the jaws turned about the approach by up to +-yaw_deg (the receiver
    may approach turned by 10 or 20 deg, and perception's wire direction is off by a few);
    offsets under min_offset_mm are not labelled."""

    placements: int = 24
    max_offset_mm: float = 8.0
    near_offset_mm: float = 2.0
    height_mm: float = 5.0
    window_shift_mm: float = 4.0
    min_offset_mm: float = 0.2
    yaw_deg: float = 25.0

    def __post_init__(self) -> None:
        if self.placements < 1:
            raise ConfigError(f"offsets.placements: must be >= 1, got {self.placements}")
        if not 0 <= self.yaw_deg <= 45:
            raise ConfigError(f"offsets.yaw_deg: must be within 0..45, got {self.yaw_deg}")
        if not 0 <= self.min_offset_mm < self.near_offset_mm <= self.max_offset_mm:
            raise ConfigError("offsets: need 0 <= min_offset_mm < near_offset_mm <= max_offset_mm")


def _across_wire(tangent: np.ndarray | None) -> dict[str, np.ndarray]:
    """Per axis, the direction whose offset the label must undo: the axis itself, or with a
    wire direction the axis's part across the (horizontal) wire."""
    if tangent is None:
        return {axis: axis_vector(axis) for axis in AXES}
    t = np.array([tangent[0], tangent[1], 0.0])
    t /= max(float(np.linalg.norm(t)), 1e-12)
    return {axis: axis_vector(axis) - (axis_vector(axis) @ t) * t for axis in AXES}


def auto_offsets(
    dataset: DemoDataset,
    arm: Arm,
    cameras: Mapping[str, Camera],
    offset_of: Callable[[], np.ndarray],
    rng: np.random.Generator,
    cfg: OffsetConfig | None = None,
    timeout_s: float = 5.0,
    wire_tangent: np.ndarray | None = None,
    arm_error: Callable[[], np.ndarray] | None = None,
    **meta: Any,
) -> int:
    """From a correct grasp position, visit random x/y offsets and label both crops of each
    placement by the direction along their axis that undoes the offset. `offset_of()` says
    where the jaws are relative to the correct position (world, m, (3,)) once the arm stopped at
    a placement: ground truth in `houston collect`, the offset from the wire that the robot's own
    jaws found as its encoders see it (`houston.control.wire_probe.WireFix.offset`) in `houston
    collect --self-supervised`, the commanded offset when an operator placed the arm. With
    the wire's direction at the grasp point (`wire_tangent`, world), only the part of the
    offset across the wire counts: moving along the wire neither helps nor harms the grasp and
    cannot be told from the crop. `arm_error()`, where the simulator knows it, says how far the
    jaws truly are from where the encoders put them (world, m, (3,)); each crop then records it
    (`arm_error_mm`), the offset of the jaws from the crop's centre before its shift. The arm
    returns to the correct position at the end. Returns the number of samples stored."""
    cfg = cfg or OffsetConfig()
    across = _across_wire(wire_tangent)
    T_correct = arm.measured_cp()
    stored = 0
    for placement in range(cfg.placements):
        scale = cfg.max_offset_mm if placement % 2 == 0 else cfg.near_offset_mm
        offset_mm = np.append(rng.uniform(-scale, scale, 2), rng.uniform(-cfg.height_mm, cfg.height_mm))
        yaw = make_T(rot_z(np.deg2rad(rng.uniform(-cfg.yaw_deg, cfg.yaw_deg))))
        if not arm.move_cp(make_T(p=offset_mm * 1e-3) @ T_correct @ yaw).accepted:
            continue
        arm.wait(timeout_s)
        actual = np.asarray(offset_of(), float)
        shift = np.append(rng.uniform(-cfg.window_shift_mm, cfg.window_shift_mm, 2), 0.0) * 1e-3
        error = {} if arm_error is None else {"arm_error_mm": [round(1e3 * float(v), 2) for v in arm_error()]}
        centre = jaw_point(arm) + shift
        for axis in AXES:
            along = float(actual @ across[axis])
            if abs(along) * 1e3 < cfg.min_offset_mm:
                continue
            spec = CROPS[axis]
            camera = cameras[spec.camera]
            crop = camera.read(crop_roi(camera, centre, spec)).rgb
            dataset.append(
                arm.name,
                axis,
                crop,
                -int(np.sign(along)),
                "auto",
                offset_mm=along * 1e3,
                placement=placement,
                **error,
                **meta,
            )
            stored += 1
    arm.move_cp(T_correct)
    arm.wait(timeout_s)
    return stored
