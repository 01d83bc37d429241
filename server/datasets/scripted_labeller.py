"""The scripted person at the mask labelling page: it labels a pair as a person does, by clicking
on the wire where it sees it, so its actions count what a person's would. Its eyes are the
simulator's needle masks beside a snapshot (the wire's pixels the gripper does not hide; never the
proposal's input, never the needle's true pose): it clicks the middle of the wire it sees where
the circle drawn misses it most, a click at a time (three spread along the wire when there is no
circle yet), until the masks drawn overlap what it sees (`accept_iou`, each image); if clicks do
not get there, it brushes what still differs; then it accepts. A pair whose needle shows less than
`min_needle_px` in either image it rejects.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from houston.core.errors import HoustonError
from houston.perception.arc_label import IMAGES, Stroke, mask_iou
from houston.perception.click_circle import polyline_distance
from houston.server.datasets.mask_labels import ACCEPTED, REJECTED, MaskLabelSession

__all__ = ["CLICK_STEP_PX", "ScriptedOperator"]

# The finest step (px of the window) a click resolves: the page shows each window enlarged
# four times, and a person clicks to a pixel of the screen.
CLICK_STEP_PX = 0.25
# How far (px) about a point it looks to see where the middle of the wire is.
WIRE_REACH_PX = 2.5


@dataclass(frozen=True)
class ScriptedOperator:
    """The scripted person: accepts once each image's drawn mask overlaps the wire it sees by
    `accept_iou`; clicks at most `max_clicks` on a pair, each at least `spacing_px` from its
    earlier clicks in that image, to the nearest CLICK_STEP_PX, and no more once the circle
    passes within `on_wire_px` of every wire pixel it sees; then brushes (one stroke per group
    of differing pixels within `group_px` of each other, at least `min_region_px` of them, radius
    `brush_px`); rejects a pair whose needle shows less than `min_needle_px` in either image."""

    accept_iou: float = 0.7
    max_clicks: int = 8
    spacing_px: float = 10.0
    on_wire_px: float = 1.0
    min_needle_px: int = 20
    min_region_px: int = 3
    group_px: int = 3
    brush_px: float = 0.5

    def __post_init__(self) -> None:
        if not 0 < self.accept_iou <= 1:
            raise HoustonError(f"scripted operator: accept_iou must be in (0, 1], got {self.accept_iou}")
        if self.max_clicks < 0 or self.min_needle_px < 1:
            raise HoustonError("scripted operator: max_clicks must be >= 0 and min_needle_px >= 1")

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
        while not self._good(session, seen) and len(self._clicks(session)) < self.max_clicks:
            clicks = self._next_clicks(session, seen)
            if not clicks:
                break  # the circle lies on all the wire it sees: what differs, the circle cannot draw
            for image, u, v in clicks:
                session.click(image, u, v)
        if not self._good(session, seen):
            self._brush(session, seen)
        session.accept()
        return ACCEPTED

    @staticmethod
    def _clicks(session: MaskLabelSession) -> list:
        return [] if session.draft is None else session.draft.clicks

    def _good(self, session: MaskLabelSession, seen: tuple[np.ndarray, np.ndarray]) -> bool:
        return min(mask_iou(a, b) for a, b in zip(session.masks(), seen, strict=True)) >= self.accept_iou

    def _next_clicks(
        self, session: MaskLabelSession, seen: tuple[np.ndarray, np.ndarray]
    ) -> list[tuple[str, float, float]]:
        """Where to click next: the wire pixel it sees farthest from the circle drawn (in either
        image, away from its earlier clicks there; none if the circle misses none by more than
        `on_wire_px`); with no circle, three along the wire (its two ends and the point farthest
        from the line between them) in the image that shows more."""
        arc = session.arc()
        if arc is None:
            k = int(np.argmax([m.sum() for m in seen]))
            wire = np.argwhere(seen[k])[:, ::-1].astype(float)
            end_a = wire[np.argmax(np.linalg.norm(wire - wire.mean(0), axis=1))]
            end_b = wire[np.argmax(np.linalg.norm(wire - end_a, axis=1))]
            along = (end_b - end_a) / max(float(np.linalg.norm(end_b - end_a)), 1e-9)
            middle = wire[np.argmax(np.abs((wire - end_a) @ np.array([-along[1], along[0]])))]
            return [(IMAGES[k], *self._on_wire(wire, p)) for p in (end_a, middle, end_b)]
        best: tuple[float, int, np.ndarray, np.ndarray] | None = None
        for k, (info, mask) in enumerate(zip(session.infos, seen, strict=True)):
            wire = np.argwhere(mask)[:, ::-1].astype(float)
            miss = polyline_distance(wire, info.project_left(arc.points()))
            if miss.max() <= self.on_wire_px:
                continue
            earlier = np.array([[c.u, c.v] for c in self._clicks(session) if c.image == IMAGES[k]])
            if len(earlier):
                near = np.min(np.linalg.norm(wire[:, None] - earlier[None], axis=2), axis=1) < self.spacing_px
                miss = np.where(near, -1.0, miss)
            i = int(np.argmax(miss))
            if best is None or miss[i] > best[0]:
                best = (float(miss[i]), k, wire[i], wire)
        if best is None:
            return []
        _, k, pixel, wire = best
        return [(IMAGES[k], *self._on_wire(wire, pixel))]

    @staticmethod
    def _on_wire(wire: np.ndarray, pixel: np.ndarray) -> tuple[float, float]:
        """The middle of the wire it sees at `pixel` (the mean of its pixels within WIRE_REACH_PX,
        taken again about that mean until it settles: across the wire, not at its edge), to the
        nearest CLICK_STEP_PX: where a person clicks on the enlarged window."""
        centre = pixel.astype(float)
        for _ in range(5):
            near = wire[np.linalg.norm(wire - centre, axis=1) <= WIRE_REACH_PX]
            if not len(near):
                break
            centre = near.mean(axis=0)
        u, v = np.round(centre / CLICK_STEP_PX) * CLICK_STEP_PX
        return float(u), float(v)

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
