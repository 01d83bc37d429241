"""Labelling needle masks on a lab's own stereo snapshots (images without ground truth, as a real
robot's are): each pair is proposed a mask from the current segmentation network and the
known-radius circle it fits, drawn into both images; the operator accepts it, corrects it (drags
the arc's ends, moves or turns the circle, paints or erases) or rejects the pair.

`MaskLabels` is what is stored, under OUT: `labels.jsonl`, one line per decision (appended with
fsync, so a kill loses at most the pair being labelled) or per undo, and `in_gripper/`, the
accepted pairs' windows and masks in the format `houston train segmentation` reads (a decision
is written to the dataset before its line; an undo takes the sample out of the dataset's
manifest). `MaskLabelSession` is one operator's pass over a folder of snapshots, resumed where
the journal stops; the console's Masks tab and `houston label masks` drive it. `ScriptedOperator`
labels as a person would, looking at the image and the proposal, its eyes the simulator's
truth masks beside a snapshot (never the proposal's input).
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
from houston.perception.arc_label import IMAGES, ArcLabel, Stroke, label_masks, mask_iou
from houston.perception.calibration_yaml import read_camera_info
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
    "ScriptedOperator",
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
    """The label being made of the current pair: the arc and the strokes so far, the history of
    edits (for undo) and the operator's actions on this pair."""

    arc: ArcLabel | None
    strokes: list[Stroke] = field(default_factory=list)
    history: list[tuple[ArcLabel | None, int]] = field(default_factory=list)
    actions: int = 0


def _read_mask(path: Path) -> np.ndarray | None:
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    return None if image is None else image > 127


class MaskLabelSession:
    """Labelling the snapshot folders under `pairs` into `out`, proposals from `estimator` on the
    gripper's window of each pair (the whole pair without a gripper.json), for a needle of
    `radius_m` (none: each snapshot's own) and wire `wire_diameter_m`."""

    def __init__(
        self,
        pairs: Path,
        out: Path,
        estimator: StereoNeedleEstimator,
        wire_diameter_m: float,
        radius_m: float | None = None,
    ) -> None:
        self.folders = pair_folders(Path(pairs), "pairs")
        self.pairs_root = Path(pairs)
        self.store = MaskLabels(out)
        self.estimator = estimator
        self.wire_diameter_m = wire_diameter_m
        self.radius_m = radius_m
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

    def _edit(self, arc: ArcLabel | None, stroke: Stroke | None = None) -> None:
        draft = self._draft()
        draft.history.append((draft.arc, len(draft.strokes)))
        draft.arc = arc
        if stroke is not None:
            draft.strokes.append(stroke)
        draft.actions += 1

    def _draft(self) -> Draft:
        if self.draft is None:
            raise HoustonError("every pair is labelled; nothing to edit")
        return self.draft

    def arc(self) -> ArcLabel:
        """The circle being edited (HoustonError if there is none)."""
        return self._arc()

    def _arc(self) -> ArcLabel:
        arc = self._draft().arc
        if arc is None:
            raise HoustonError(
                "no circle to edit on this pair (the network found none): paint the wire, or place one"
            )
        return arc

    def place_arc(self, arc: ArcLabel) -> None:
        """Put a circle where none was proposed (or replace the one there)."""
        self._edit(arc)

    def drag_ends(self, start_rad: float, end_rad: float) -> None:
        self._edit(self._arc().with_ends(start_rad, end_rad))

    def move(self, offset_m: np.ndarray) -> None:
        self._edit(self._arc().moved(offset_m))

    def turn(self, axis: np.ndarray, angle_rad: float) -> None:
        self._edit(self._arc().turned(axis, angle_rad))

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
            draft.arc, kept = draft.history.pop()
            del draft.strokes[kept:]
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


@dataclass(frozen=True)
class ScriptedOperator:
    """Labels as a person would: accepts a proposal whose masks already overlap the wire it
    sees (`accept_iou`, each image), else puts the circle where the wire is (move, turn, drag both
    ends: three actions) and brushes over what still differs (one stroke per group of differing
    pixels within `group_px` of each other, at least `min_region_px` of them); rejects a pair
    whose needle shows less than `min_needle_px` in either image. Its eyes are the truth masks
    beside a simulated snapshot and the truth in its gripper.json."""

    accept_iou: float = 0.7
    min_region_px: int = 1
    group_px: int = 3
    min_needle_px: int = 20
    brush_px: float = 0.5

    def label(self, session: MaskLabelSession) -> str:
        """Label the current pair; its verdict."""
        seen = session.truth_masks()
        if seen is None:
            raise HoustonError(
                "the scripted operator needs the truth masks beside each snapshot (a simulated one)"
            )
        if min(int(m.sum()) for m in seen) < self.min_needle_px:
            session.reject()
            return REJECTED
        if min(mask_iou(a, b) for a, b in zip(session.masks(), seen, strict=True)) < self.accept_iou:
            self._place_true_arc(session)
            self._brush(session, seen)
        session.accept()
        return ACCEPTED

    def _place_true_arc(self, session: MaskLabelSession) -> None:
        folder = session.folders[session.index]
        truth = read_gripper_file(folder / GRIPPER_FILE).truth if (folder / GRIPPER_FILE).exists() else None
        if truth is None:
            return
        arc_rad = TRAINING_NEEDLE.arc_rad
        target = ArcLabel.from_pose(truth.T_left_needle(), truth.radius_m, arc_rad, session.wire_diameter_m)
        arc = session.draft.arc if session.draft is not None else None
        if arc is None:
            session.place_arc(target)
            return
        session.move(target.center_m - arc.center_m)
        axis = np.cross(arc.normal, target.normal)
        if np.linalg.norm(axis) > 1e-9:
            session.turn(axis, float(np.arctan2(np.linalg.norm(axis), arc.normal @ target.normal)))
        turned = session.arc()
        # The true ends in the circle's own angles, now that it lies in the wire's plane.
        offset = float(
            np.arctan2(np.cross(turned.x_axis, target.x_axis) @ turned.normal, turned.x_axis @ target.x_axis)
        )
        session.drag_ends(target.start_rad + offset, target.end_rad + offset)

    def _brush(self, session: MaskLabelSession, seen: tuple[np.ndarray, np.ndarray]) -> None:
        """One stroke over each group of differing pixels (those within `group_px` of each other,
        as one sweep of a brush covers them)."""
        near = np.ones((2 * self.group_px + 1,) * 2, np.uint8)
        for image, drawn, want in zip(IMAGES, session.masks(), seen, strict=True):
            for paint, region in ((True, want & ~drawn), (False, drawn & ~want)):
                grouped = cv2.dilate(region.astype(np.uint8), near)
                count, groups = cv2.connectedComponents(grouped, connectivity=8)
                for k in range(1, count):
                    vs, us = np.nonzero(region & (groups == k))
                    if len(vs) >= self.min_region_px:
                        points = tuple((float(u), float(v)) for u, v in zip(us, vs, strict=True))
                        session.stroke(Stroke(image, points, self.brush_px, paint))
