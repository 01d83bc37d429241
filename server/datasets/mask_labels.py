"""Labelling needle masks on a lab's own stereo snapshots (images without ground truth, as a real
robot's are): each pair is proposed a mask from the current segmentation network and the
known-radius circle it fits, drawn into both images; the operator accepts it, corrects it (clicks
points on the wire in either image, and the circle of known radius in 3D is fitted to them and
drawn in both: `houston.perception.click_circle`; a click moved is a click made again; the brush
paints or erases what the circle cannot draw) or rejects the pair.

`MaskLabels` is what is stored, under OUT: `labels.jsonl`, one line per decision (appended with
fsync, so a kill loses at most the pair being labelled) or per undo, and `in_gripper/`, the
accepted pairs' windows and masks in the format `houston train segmentation` reads (a decision
is written to the dataset before its line; an undo takes the sample out of the dataset's
manifest). `MaskLabelSession` is one operator's pass over a folder of snapshots, resumed where
the journal stops; the console's Masks tab and `houston label masks` drive it (the scripted person
that stands in for a person is `houston.server.datasets.scripted_labeller`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.records import JsonlManifest
from houston.core.segmentation_data import APPEARANCE_FIELD, BENCH_APPEARANCE, IN_GRIPPER_SET
from houston.perception.arc_label import IMAGES, ArcLabel, Stroke, label_masks
from houston.perception.calibration_yaml import read_camera_info
from houston.perception.click_circle import (
    MIN_CLICKS_WITHOUT_START,
    ArcPose,
    PixelClick,
    check_inside,
    fit_clicks,
)
from houston.perception.dataset import DatasetWriter
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.pair_folder import (
    GRIPPER_FILE,
    LEFT_IMAGE,
    LEFT_INFO,
    RIGHT_IMAGE,
    RIGHT_INFO,
    TRUTH_MASK_FILES,
    pair_folders,
    read_gripper_file,
)
from houston.server.datasets.pair_estimates import StereoPair, gripper_window, load_pair
from houston.sim.needle import TRAINING_NEEDLE

__all__ = [
    "ACCEPTED",
    "DEFAULT_WIRE_DIAMETER_M",
    "JOURNAL",
    "REJECTED",
    "Draft",
    "LabelTally",
    "MaskLabelSession",
    "MaskLabels",
    "Proposal",
]

JOURNAL = "labels.jsonl"
# The catalogue's training needle's wire: what a lab labels unless it says otherwise.
DEFAULT_WIRE_DIAMETER_M = TRAINING_NEEDLE.wire_diameter_m
ACCEPTED, REJECTED = "accepted", "rejected"


class MaskLabels:
    """The decisions taken so far under `root` and the dataset of the accepted pairs."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        self.journal = JsonlManifest(self.root / JOURNAL)
        self.dataset = DatasetWriter(self.root / IN_GRIPPER_SET)

    def decisions(self) -> list[dict[str, Any]]:
        """The standing decisions in the order they were taken (undone ones left out)."""
        standing: list[dict[str, Any]] = []
        for entry in self.journal.entries():
            if entry.get("undo"):
                if standing:
                    standing.pop()
            elif "pair" in entry:
                standing.append(entry)
        return standing

    def tally(self) -> LabelTally:
        """What the standing decisions add up to."""
        standing = self.decisions()
        accepted = [d for d in standing if d["verdict"] == ACCEPTED]
        return LabelTally(
            len(accepted),
            len(standing) - len(accepted),
            sum(int(d["actions"]) for d in standing),
            sum(int(d["actions"]) > 1 for d in accepted),
        )

    def decide(
        self,
        record: dict[str, Any],
        sample: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None,
        entry: dict[str, Any],
    ) -> None:
        """Store one decision: the accepted sample (left, right, left mask, right mask) first,
        then its journal line."""
        if sample is not None:
            self.dataset.append(int(record["id"]), *sample, entry)
        self.journal.append(record)

    def undo(self) -> dict[str, Any] | None:
        """Take back the last standing decision; the decision taken back (None: there was none)."""
        standing = self.decisions()
        if not standing:
            return None
        last = standing[-1]
        if last["verdict"] == ACCEPTED:
            self.dataset.remove(int(last["id"]))
        self.journal.append({"undo": True, "pair": last["pair"]})
        return last


@dataclass(frozen=True)
class LabelTally:
    """What the standing decisions add up to: accepted and rejected pairs, the operator's actions
    on them (each accept or reject counted), and the accepted pairs that took an edit."""

    accepted: int
    rejected: int
    actions: int
    corrected: int

    def line(self) -> str:
        pairs = self.accepted + self.rejected
        per_image = self.actions / pairs if pairs else 0.0
        return (
            f"{self.accepted} accepted ({self.corrected} corrected), {self.rejected} rejected; "
            f"{self.actions} operator actions, {per_image:.2f} per image"
        )


@dataclass(frozen=True)
class Proposal:
    """What the current network proposes for a pair: the fitted arc (None if it found no circle)
    and its cleaned masks (left, right)."""

    arc: ArcLabel | None
    masks: tuple[np.ndarray, np.ndarray]


@dataclass
class Draft:
    """The label being made of the current pair: the arc, the clicks it was fitted to and the
    strokes so far, the history of edits (for undo: the arc, strokes and clicks before each) and
    the operator's actions on this pair."""

    arc: ArcLabel | None
    strokes: list[Stroke] = field(default_factory=list)
    clicks: list[PixelClick] = field(default_factory=list)
    history: list[tuple[ArcLabel | None, int, tuple[PixelClick, ...]]] = field(default_factory=list)
    actions: int = 0


def _read_mask(path: Path) -> np.ndarray | None:
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    return None if image is None else image > 127


class MaskLabelSession:
    """Labelling the snapshot folders under `pairs` into `out`, proposals from `estimator` on the
    gripper's window of each pair (the whole pair without a gripper.json), for a needle of
    `radius_m` (none: each snapshot's own), wire `wire_diameter_m` and an arc spanning `arc_rad`
    (the circle clicks are fitted to)."""

    def __init__(
        self,
        pairs: Path,
        out: Path,
        estimator: StereoNeedleEstimator,
        wire_diameter_m: float,
        radius_m: float | None = None,
        arc_rad: float = TRAINING_NEEDLE.arc_rad,
    ) -> None:
        self.folders = pair_folders(Path(pairs), "pairs")
        self.pairs_root = Path(pairs)
        self.store = MaskLabels(out)
        self.estimator = estimator
        self.wire_diameter_m = wire_diameter_m
        self.radius_m = radius_m
        if not (np.isfinite(arc_rad) and 0 < arc_rad <= 2 * np.pi):
            raise HoustonError(f"the needle's arc must span (0, 2π] rad, got {arc_rad}")
        self.arc_rad = arc_rad
        self.pair: StereoPair | None = None
        self.proposal: Proposal | None = None
        self.draft: Draft | None = None
        self.index = -1
        self.radius_of_pair = 0.0
        self.open_next()

    # ------------------------------------------------------------------ where we are
    def name(self, folder: Path) -> str:
        return str(folder.relative_to(self.pairs_root)) if folder != self.pairs_root else "."

    def counts(self) -> tuple[int, int, int]:
        """(accepted, rejected, pairs in all)."""
        standing = self.store.decisions()
        accepted = sum(d["verdict"] == ACCEPTED for d in standing)
        return accepted, len(standing) - accepted, len(self.folders)

    @property
    def done(self) -> bool:
        return self.index < 0

    def status(self) -> str:
        accepted, rejected, total = self.counts()
        where = "every pair labelled" if self.done else f"pair {self.name(self.folders[self.index])}"
        return f"{accepted} accepted, {rejected} rejected of {total}; {where}"

    def rescan(self) -> None:
        """List the snapshots again (one was added) and, with every earlier one decided, open the
        first new one."""
        self.folders = pair_folders(self.pairs_root, "pairs")
        if self.done:
            self.open_next()

    def open_next(self) -> None:
        """Open the first pair not decided yet (none: every pair is)."""
        decided = {d["pair"] for d in self.store.decisions()}
        todo = [i for i, f in enumerate(self.folders) if self.name(f) not in decided]
        self._open(todo[0] if todo else -1)

    def _open(self, index: int) -> None:
        self.index = index
        self.pair = self.proposal = self.draft = None
        if index < 0:
            return
        folder = self.folders[index]
        pair = load_pair(folder / LEFT_IMAGE, folder / RIGHT_IMAGE, folder / LEFT_INFO, folder / RIGHT_INFO)
        gripper = read_gripper_file(folder / GRIPPER_FILE) if (folder / GRIPPER_FILE).exists() else None
        radius = self.radius_m or (gripper.radius_m if gripper is not None and gripper.radius_m else None)
        if radius is None:
            raise HoustonError(f"{folder}: no needle radius (no gripper.json radius_m); give --radius")
        if gripper is not None and gripper.gripper_m is not None:
            pair = gripper_window(pair, gripper.gripper_m)
        hint = None if gripper is None else gripper.gripper_m
        state = self.estimator.estimate(
            pair.rgb_left, pair.rgb_right, pair.info_left, pair.info_right, radius, hint
        )
        masks = self.estimator.last_masks or (np.zeros(pair.rgb_left.shape[:2], bool),) * 2
        self.pair, self.radius_of_pair = pair, radius
        self.proposal = Proposal(ArcLabel.from_state(state, radius, self.wire_diameter_m), masks)
        self.draft = Draft(self.proposal.arc)

    # ------------------------------------------------------------------ the label
    @property
    def infos(self) -> tuple[CameraInfo, CameraInfo]:
        assert self.pair is not None
        return self.pair.info_left, self.pair.info_right

    def masks(self) -> tuple[np.ndarray, np.ndarray]:
        """The current pair's masks as the draft stands (left, right)."""
        assert self.draft is not None and self.proposal is not None
        return label_masks(self.draft.arc, self.proposal.masks, tuple(self.draft.strokes), self.infos)

    def _edit(
        self, arc: ArcLabel | None, stroke: Stroke | None = None, clicks: list[PixelClick] | None = None
    ) -> None:
        draft = self._draft()
        draft.history.append((draft.arc, len(draft.strokes), tuple(draft.clicks)))
        draft.arc = arc
        if stroke is not None:
            draft.strokes.append(stroke)
        if clicks is not None:
            draft.clicks = clicks
        draft.actions += 1

    def _draft(self) -> Draft:
        if self.draft is None:
            raise HoustonError("every pair is labelled; nothing to edit")
        return self.draft

    def arc(self) -> ArcLabel | None:
        """The circle as the draft stands (None: none yet)."""
        return self._draft().arc

    def start_pose(self) -> ArcPose | None:
        """The circle clicks are fitted from: the network's proposal (None: it found none)."""
        if self.proposal is None or self.proposal.arc is None:
            return None
        return ArcPose.of_arc(self.proposal.arc, self.arc_rad)

    def click(self, image: str, u: float, v: float) -> str:
        """A click on the wire at pixel (u, v) of `image` (left or right): the circle fitted
        again to every click so far; what became of it, in words. Too few clicks to fit (with no
        proposal to start from) keep the click and say how many more; a click outside its image,
        or clicks no circle of the needle's fits, are refused (ClickFitError)."""
        return self._refit([*self._draft().clicks, PixelClick(image, u, v)])

    def move_click(self, index: int, u: float, v: float) -> str:
        """Move click `index` (in the order made) to pixel (u, v) of its image and fit again."""
        clicks = list(self._draft().clicks)
        if not 0 <= index < len(clicks):
            raise HoustonError(f"no click {index} on this pair ({len(clicks)} made)")
        clicks[index] = PixelClick(clicks[index].image, u, v)
        return self._refit(clicks)

    def nearest_click(self, image: str, u: float, v: float, within_px: float) -> int | None:
        """The index of the click in `image` nearest pixel (u, v), if within `within_px`."""
        best, index = within_px, None
        for k, c in enumerate(self._draft().clicks):
            distance = float(np.hypot(c.u - u, c.v - v))
            if c.image == image and distance <= best:
                best, index = distance, k
        return index

    def _refit(self, clicks: list[PixelClick]) -> str:
        draft, start = self._draft(), self.start_pose()
        check_inside(clicks, self.infos)
        most = max(sum(c.image == name for c in clicks) for name in IMAGES)
        if start is None and most < MIN_CLICKS_WITHOUT_START:
            self._edit(draft.arc, clicks=clicks)
            more = MIN_CLICKS_WITHOUT_START - most
            return f"no circle to start from: {more} more click(s) along the wire in one image"
        last = () if draft.arc is None or not draft.clicks else (ArcPose.of_arc(draft.arc, self.arc_rad),)
        fit = fit_clicks(clicks, self.infos, self.radius_of_pair, self.arc_rad, start, last)
        self._edit(fit.pose.arc(self.wire_diameter_m), clicks=clicks)
        return f"circle fitted to {fit.used} of {len(clicks)} clicks, {fit.rms_px:.2f} px rms"

    def stroke(self, stroke: Stroke) -> None:
        self._edit(self._draft().arc, stroke)

    # ------------------------------------------------------------------ decisions
    def accept(self) -> None:
        """Store the pair with its masks as the draft stands, and open the next."""
        self._decide(ACCEPTED)

    def reject(self) -> None:
        """Store that the pair has no usable needle, and open the next."""
        self._decide(REJECTED)

    def _decide(self, verdict: str) -> None:
        draft = self._draft()
        assert self.pair is not None
        folder = self.folders[self.index]
        sample_id = max((int(d.get("id", -1)) for d in self.store.journal.entries()), default=-1) + 1
        record = {
            "pair": self.name(folder),
            "verdict": verdict,
            "id": sample_id,
            "actions": draft.actions + 1,  # the accept or reject itself
            "arc": None if draft.arc is None else draft.arc.to_json(),
            "strokes": [s.to_json() for s in draft.strokes],
            "clicks": [c.to_json() for c in draft.clicks],
            "proposed_arc": self.proposal is not None and self.proposal.arc is not None,
        }
        sample = entry = None
        if verdict == ACCEPTED:
            left_mask, right_mask = self.masks()
            sample = (self.pair.rgb_left, self.pair.rgb_right, left_mask, right_mask)
            entry = {
                "kind": IN_GRIPPER_SET,
                APPEARANCE_FIELD: BENCH_APPEARANCE,
                "left_info": self.pair.info_left.to_json(),
                "right_info": self.pair.info_right.to_json(),
                "radius_m": self.radius_of_pair,
                "wire_diameter_m": self.wire_diameter_m,
                "labelled_from": self.name(folder),
            }
        self.store.decide(record, sample, entry or {})
        self.open_next()

    def undo(self) -> str:
        """Take back the last edit of this pair, or (with none) the last decision, reopening its
        pair; what was undone, in words."""
        draft = self.draft
        if draft is not None and draft.history:
            draft.arc, kept, clicks = draft.history.pop()
            del draft.strokes[kept:]
            draft.clicks = list(clicks)
            draft.actions += 1
            return "the last edit"
        last = self.store.undo()
        if last is None:
            return "nothing (no decision yet)"
        self._open(next(i for i, f in enumerate(self.folders) if self.name(f) == last["pair"]))
        return f"the {last['verdict']} pair {last['pair']}"

    def truth_masks(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The simulator's needle masks of the current pair's window (None: none beside it)."""
        if self.pair is None:
            return None
        folder = self.folders[self.index]
        full = [_read_mask(folder / name) for name in TRUTH_MASK_FILES]
        if any(m is None for m in full):
            return None
        out = []
        for info_full, info_window, mask in zip(self._full_infos(folder), self.infos, full, strict=True):
            u0 = round(info_full.P[0, 2] - info_window.P[0, 2])
            v0 = round(info_full.P[1, 2] - info_window.P[1, 2])
            assert mask is not None
            out.append(mask[v0 : v0 + info_window.height, u0 : u0 + info_window.width])
        return out[0], out[1]

    @staticmethod
    def _full_infos(folder: Path) -> tuple[CameraInfo, CameraInfo]:
        return read_camera_info(folder / LEFT_INFO), read_camera_info(folder / RIGHT_INFO)
