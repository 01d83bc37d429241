"""The needle's arc from a few clicks on the wire: a person clicks points on the wire in either
image of a rectified pair, and the circle of known radius in 3D whose projected arc passes nearest
the clicks is fitted (least squares on each click's distance, px, to the arc drawn in its image),
so the one 3D arc shows in both images (stereo-consistent: a click in one image moves the arc in
the other too).

The arc is the needle frame's (`T_left_needle`, left optical frame, m): origin the centre, z the
unit normal, angle 0 on its x axis, running counter-clockwise about z to `arc_rad`. The fit starts
from the circle there already is (the network's proposal; also from the last fit and from the
clicks' own circle, the best of them kept) and, with none, from the clicks themselves (their circle
in the image, at the depth its radius in pixels gives). A weak pull toward the start (the
proposal) keeps a fit of fewer clicks than the arc's six degrees of freedom where the start had it;
it fades as clicks come, gone at PRIOR_FADES_AT clicks (PRIOR_KEPT of it stays while one image
has fewer than two: depth from one camera rests on the known radius alone).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from houston.core.errors import HoustonError
from houston.core.interfaces import CameraInfo
from houston.core.transforms import rot_x, rot_y, so3_exp, so3_log
from houston.perception.arc_label import IMAGES, ArcLabel

__all__ = [
    "MIN_CLICKS_WITHOUT_START",
    "ArcPose",
    "ClickFit",
    "ClickFitError",
    "PixelClick",
    "check_inside",
    "click_rays",
    "fit_clicks",
    "polyline_distance",
    "projected_arc",
]

MIN_CLICKS_WITHOUT_START = 3  # clicks a fit needs with no circle to start from
MIN_SPREAD_PX = 4.0  # ... spread at least this far apart (px) in one image
ARC_SAMPLES = 64  # points along the arc whose projected polyline the clicks are measured to
CLICK_SCALE_PX = 2.0  # beyond this distance (px) a click's pull grows linearly (a mis-click)
USED_WITHIN_PX = 3.0  # a click this near (px) the fitted arc counts as used
# The pull toward the start: one click's 1 px weighs as much as this move of the centre (m) or
# turn of the circle (rad).
PRIOR_CENTER_M = 0.003
PRIOR_TURN_RAD = 0.3
PRIOR_FADES_AT = 6  # clicks at which the pull toward the start is gone ...
PRIOR_KEPT = 0.3  # ... unless an image has fewer than 2 (depth, seen from one camera, is weak)
# Tilts (rad, about the left camera's x and y) of the start circles tried without a prior.
SEED_TILTS_RAD = (0.0, 0.7, -0.7)


class ClickFitError(HoustonError):
    """The clicks cannot fix a circle: too few, too close together, outside their image, or the
    fit put the circle behind the camera."""


@dataclass(frozen=True)
class PixelClick:
    """A click on the wire: the image it was made in (`IMAGES`: left or right) and its pixel
    (u right, v down; px, pixel centres at integers)."""

    image: str
    u: float
    v: float

    def __post_init__(self) -> None:
        if self.image not in IMAGES:
            raise ClickFitError(f"click: image must be one of {', '.join(IMAGES)}, got {self.image!r}")
        if not (np.isfinite(self.u) and np.isfinite(self.v)):
            raise ClickFitError(f"click: its pixel must be finite, got ({self.u}, {self.v})")

    @property
    def camera(self) -> int:
        """0 for the left image, 1 for the right."""
        return IMAGES.index(self.image)

    def to_json(self) -> dict:
        return {"image": self.image, "u": self.u, "v": self.v}

    @staticmethod
    def from_json(data: dict) -> PixelClick:
        return PixelClick(str(data["image"]), float(data["u"]), float(data["v"]))


@dataclass(frozen=True)
class ArcPose:
    """The needle frame (4, 4) in the left optical frame (m; z the normal, x at the arc's start),
    the radius (m) and the arc's span (rad) from its start."""

    T_left_needle: np.ndarray
    radius_m: float
    arc_rad: float

    def __post_init__(self) -> None:
        if self.T_left_needle.shape != (4, 4) or not np.all(np.isfinite(self.T_left_needle)):
            raise ClickFitError("arc pose: T_left_needle must be a finite (4, 4) transform")
        if not (np.isfinite(self.radius_m) and self.radius_m > 0):
            raise ClickFitError(f"arc pose: the radius must be positive, got {self.radius_m}")
        if not (np.isfinite(self.arc_rad) and 0 < self.arc_rad <= 2 * np.pi):
            raise ClickFitError(f"arc pose: the arc must span (0, 2π] rad, got {self.arc_rad}")

    def arc(self, wire_diameter_m: float) -> ArcLabel:
        """The arc label of this pose (what the masks are drawn from)."""
        return ArcLabel.from_pose(self.T_left_needle, self.radius_m, self.arc_rad, wire_diameter_m)

    @staticmethod
    def of_arc(arc: ArcLabel, arc_rad: float) -> ArcPose:
        """The pose of an arc label, its start at angle 0 and its span `arc_rad` (a proposal's
        arc spans what the network saw; the needle spans its catalogue arc), centred on the span
        the label has."""
        n = arc.normal / np.linalg.norm(arc.normal)
        middle = 0.5 * (arc.start_rad + arc.end_rad) - 0.5 * arc_rad
        x = so3_exp(n * middle) @ arc.x_axis
        x = x - (x @ n) * n
        x /= np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(n, x), n])
        T[:3, 3] = arc.center_m
        return ArcPose(T, arc.radius_m, arc_rad)


@dataclass(frozen=True)
class ClickFit:
    """A fitted arc: its pose, each click's distance (px) to the arc drawn in its image (in the
    clicks' order), and how many clicks lie within USED_WITHIN_PX of it (the rest it overrode)."""

    pose: ArcPose
    residuals_px: np.ndarray
    used: int

    @property
    def rms_px(self) -> float:
        """Root mean square of the clicks' distances (px)."""
        return float(np.sqrt(np.mean(self.residuals_px**2))) if len(self.residuals_px) else 0.0


def projected_arc(pose: ArcPose, info: CameraInfo, samples: int = ARC_SAMPLES) -> np.ndarray:
    """(samples, 2) pixels of the arc's centreline in the image of `info` (its P maps left-frame
    points, the baseline in); NaN where a point is not in front of the camera."""
    return info.project_left(_points(pose.T_left_needle[:3, :3], pose.T_left_needle[:3, 3], pose, samples))


def click_rays(click: PixelClick, infos: tuple[CameraInfo, CameraInfo]) -> tuple[np.ndarray, np.ndarray]:
    """The ray (origin (3,), unit direction (3,); left optical frame, m) a click looks along."""
    P = infos[click.camera].P
    origin = np.array([-P[0, 3] / P[0, 0], -P[1, 3] / P[1, 1], 0.0])
    direction = np.array([(click.u - P[0, 2]) / P[0, 0], (click.v - P[1, 2]) / P[1, 1], 1.0])
    return origin, direction / np.linalg.norm(direction)


def _points(R: np.ndarray, c: np.ndarray, pose: ArcPose, samples: int) -> np.ndarray:
    angles = np.linspace(0.0, pose.arc_rad, samples)
    return c + pose.radius_m * (np.cos(angles)[:, None] * R[:, 0] + np.sin(angles)[:, None] * R[:, 1])


def polyline_distance(q: np.ndarray, line: np.ndarray) -> np.ndarray:
    """(K,) distances of points q (K, 2) to the polyline (N, 2); large where it is not drawn."""
    if np.isnan(line).any():
        return np.full(len(q), 1e4)
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(np.einsum("kni,ni->kn", q[:, None] - a, ab) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
    nearest = a + t[..., None] * ab
    return np.sqrt(((q[:, None] - nearest) ** 2).sum(-1).min(1))


class _Problem:
    """The least-squares problem about a start pose: parameters the centre's move (m, scaled by
    PRIOR_CENTER_M) and the turn (rotation vector, scaled by PRIOR_TURN_RAD); residuals each
    click's (robust) and the pull toward `anchor` (when given)."""

    def __init__(
        self,
        clicks: Sequence[PixelClick],
        infos: tuple[CameraInfo, CameraInfo],
        start: ArcPose,
        anchor: ArcPose | None,
    ):
        self.start, self.anchor = start, anchor
        self.q = [np.array([[c.u, c.v] for c in clicks if c.camera == k]).reshape(-1, 2) for k in (0, 1)]
        self.order = [np.array([i for i, c in enumerate(clicks) if c.camera == k], int) for k in (0, 1)]
        self.infos = infos
        self.count = len(clicks)
        seen_by_both = min(len(q) for q in self.q) >= 2
        self.fade = max(0.0 if seen_by_both else PRIOR_KEPT, 1.0 - len(clicks) / PRIOR_FADES_AT)

    def pose(self, x: np.ndarray) -> ArcPose:
        T0 = self.start.T_left_needle
        T = np.eye(4)
        T[:3, :3] = so3_exp(x[3:] * PRIOR_TURN_RAD) @ T0[:3, :3]
        T[:3, 3] = T0[:3, 3] + x[:3] * PRIOR_CENTER_M
        return ArcPose(T, self.start.radius_m, self.start.arc_rad)

    def distances(self, pose: ArcPose) -> np.ndarray:
        R, c = pose.T_left_needle[:3, :3], pose.T_left_needle[:3, 3]
        points = _points(R, c, pose, ARC_SAMPLES)
        out = np.zeros(self.count)
        for k in (0, 1):
            if len(self.q[k]):
                out[self.order[k]] = polyline_distance(self.q[k], self.infos[k].project_left(points))
        return out

    def residuals(self, x: np.ndarray) -> np.ndarray:
        pose = self.pose(x)
        r = self.distances(pose) / CLICK_SCALE_PX
        parts = [np.sqrt(2.0 * (np.sqrt(1.0 + r * r) - 1.0))]  # soft-l1: a mis-click pulls linearly
        if self.anchor is not None and self.fade > 0:
            A, T = self.anchor.T_left_needle, pose.T_left_needle
            parts.append(self.fade * (T[:3, 3] - A[:3, 3]) / PRIOR_CENTER_M)
            parts.append(self.fade * so3_log(T[:3, :3] @ A[:3, :3].T) / PRIOR_TURN_RAD)
        else:
            parts.append(1e-3 * x)
        return np.concatenate(parts)

    def solve(self) -> tuple[ArcPose, float]:
        result = least_squares(self.residuals, np.zeros(6), method="lm", x_scale=1.0, max_nfev=400)
        return self.pose(result.x), float(np.sum(result.fun**2))


def _start_poses(
    clicks: Sequence[PixelClick], infos: tuple[CameraInfo, CameraInfo], radius_m: float, arc_rad: float
) -> list[ArcPose]:
    """Circles to start from without a prior: in the image with the most clicks, their circle
    (least squares, algebraic) at the depth its pixel radius gives, facing the camera or tilted,
    its arc turned to run over the clicks."""
    camera = int(np.argmax([sum(c.camera == k for c in clicks) for k in (0, 1)]))
    mine = [c for c in clicks if c.camera == camera]
    uv = np.array([[c.u, c.v] for c in mine])
    spread = float(np.max(np.linalg.norm(uv[:, None] - uv[None], axis=-1)))
    if len(mine) < MIN_CLICKS_WITHOUT_START or spread < MIN_SPREAD_PX:
        raise ClickFitError(
            f"with no circle to start from, click at least {MIN_CLICKS_WITHOUT_START} points along the "
            f"wire in one image, at least {MIN_SPREAD_PX:g} px apart"
        )
    A = np.column_stack([uv, np.ones(len(uv))])
    sol, *_ = np.linalg.lstsq(A, (uv**2).sum(1), rcond=None)
    centre_px = sol[:2] / 2
    radius_px = float(np.sqrt(max(sol[2] + centre_px @ centre_px, 0.0)))
    fx = infos[camera].P[0, 0]
    # Clicks in a line (a circle seen edge on, or too short a stretch): take the spread as its size.
    radius_px = float(np.clip(radius_px, spread / 2, 4 * spread)) if np.isfinite(radius_px) else spread
    depth = fx * radius_m / radius_px
    if not np.isfinite(depth) or depth <= 0:
        raise ClickFitError("the clicks give no circle in front of the camera; click along the wire")
    origin, direction = click_rays(PixelClick(IMAGES[camera], *centre_px), infos)
    centre = origin + direction * depth / direction[2]
    rays = [click_rays(c, infos) for c in mine]
    poses = []
    for tilt_x in SEED_TILTS_RAD:
        for tilt_y in SEED_TILTS_RAD if tilt_x == 0 else (0.0,):
            R_plane = rot_x(tilt_x) @ rot_y(tilt_y) @ rot_x(np.pi)  # z toward the camera, tilted
            n = R_plane[:, 2]
            x0, y0 = R_plane[:, 0], R_plane[:, 1]
            angles = []
            for o, d in rays:
                s = ((centre - o) @ n) / (d @ n) if abs(d @ n) > 1e-9 else (centre - o)[2] / d[2]
                p = o + s * d - centre
                angles.append(np.arctan2(p @ y0, p @ x0))
            start = _arc_start(np.array(angles), arc_rad)
            R = R_plane @ so3_exp(np.array([0.0, 0.0, start]))
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, centre
            poses.append(ArcPose(T, radius_m, arc_rad))
    return poses


def _arc_start(angles: np.ndarray, arc_rad: float) -> float:
    """The start angle of an arc of `arc_rad` centred on the clicks' angles (rad): after the
    largest gap between them."""
    a = np.sort(np.mod(angles, 2 * np.pi))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * np.pi]]))
    first = int((np.argmax(gaps) + 1) % len(a))
    covered = 2 * np.pi - float(gaps.max())
    return float(a[first] - 0.5 * max(arc_rad - covered, 0.0))


def check_inside(clicks: Sequence[PixelClick], infos: tuple[CameraInfo, CameraInfo]) -> None:
    """ClickFitError naming the first click that lies outside its image."""
    for c in clicks:
        info = infos[c.camera]
        if not (-0.5 <= c.u <= info.width - 0.5 and -0.5 <= c.v <= info.height - 0.5):
            raise ClickFitError(f"a click at ({c.u:.1f}, {c.v:.1f}) lies outside the {c.image} image")


def fit_clicks(
    clicks: Sequence[PixelClick],
    infos: tuple[CameraInfo, CameraInfo],
    radius_m: float,
    arc_rad: float,
    start: ArcPose | None = None,
    guesses: Sequence[ArcPose] = (),
) -> ClickFit:
    """The arc of radius `radius_m` (m) spanning `arc_rad` (rad) whose projections pass nearest
    `clicks` in the (left, right) images of `infos`, pulled toward the pose `start` (None: from
    the clicks, which then need MIN_CLICKS_WITHOUT_START spread in one image), tried from it, from
    `guesses` (the last fit) and from the clicks' own circle, the best kept. ClickFitError for
    clicks outside their image, too few or too close, or a circle fitted behind the cameras."""
    if not clicks:
        raise ClickFitError("no clicks: click points on the wire in either image")
    check_inside(clicks, infos)
    if not (np.isfinite(radius_m) and radius_m > 0):
        raise ClickFitError(f"the needle's radius must be positive, got {radius_m}")
    anchor = None if start is None else ArcPose(start.T_left_needle, radius_m, arc_rad)
    starts = [ArcPose(g.T_left_needle, radius_m, arc_rad) for g in guesses]
    if anchor is not None:
        starts.append(anchor)
        try:
            starts += _start_poses(clicks, infos, radius_m, arc_rad)
        except ClickFitError:
            pass  # too few clicks for a circle of their own: the proposal and the last fit
    else:
        starts += _start_poses(clicks, infos, radius_m, arc_rad)
    best: tuple[ArcPose, float] | None = None
    for pose in starts:
        fitted, cost = _Problem(clicks, infos, pose, anchor).solve()
        if best is None or cost < best[1]:
            best = (fitted, cost)
    assert best is not None
    pose = best[0]
    if pose.T_left_needle[2, 3] <= 0:
        raise ClickFitError("the fitted circle lies behind the camera; click along the wire")
    distances = _Problem(clicks, infos, pose, None).distances(pose)
    return ClickFit(pose, distances, int(np.sum(distances <= USED_WITHIN_PX)))
