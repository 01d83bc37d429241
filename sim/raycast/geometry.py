"""Rays against analytic surfaces: spheres, capped cylinders, convex polyhedra, the table top and
the needle (a wire along a circle arc, found by sphere tracing its distance field).

Every ray set shares one origin (a camera or a light): `origin` (3,) and unit directions `dirs`
(N, 3), world frame, metres. `Shape.hit` returns the distance t (N,) along each ray to the first
surface beyond `t_min` (inf where there is none), `Shape.normal` the outward unit normals (N, 3)
at surface points (N, 3). Each shape carries a bounding sphere, with which `cast` skips the rays
that cannot reach it.

The ray caster keeps its own tool and needle shapes on purpose: it is the renderer perception is
tested on and never trained on, so it shares no geometry code with pybullet's URDF or the
console's meshes (its scene takes only the kinematics and the shaft's and jaws' main sizes from
`houston.core`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from houston.sim.raycast.hull import hull_planes

__all__ = [
    "CLUSTER_M",
    "HIT_TOLERANCE_M",
    "MAX_STEPS",
    "NO_HIT",
    "STEP_FRACTION",
    "TIP_RADIUS_FRACTION",
    "Clusters",
    "ConvexPolyhedron",
    "Cylinder",
    "NeedleArc",
    "Shape",
    "Sphere",
    "TableTop",
    "cast",
    "cone_mask",
    "culling_clusters",
    "normals_at",
]

NO_HIT = np.inf
# Sphere tracing of the needle: a hit is a point within HIT_TOLERANCE_M of the surface; each step
# goes STEP_FRACTION of the distance (the tapered tip's field is not exactly a distance).
HIT_TOLERANCE_M = 1e-6
STEP_FRACTION = 0.9
MAX_STEPS = 160
# Radius of the needle's point, as a fraction of the wire radius, where the taper ends.
TIP_RADIUS_FRACTION = 0.05
_PARALLEL = 1e-12
# Shapes smaller than this (m, bounding radius) and this close share one culling test.
CLUSTER_M = 0.03
_CULL_CHUNK = 1 << 18  # rays per culling product, to bound its memory


def _local_rays(
    T_world_local: np.ndarray, origin: np.ndarray, dirs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """A ray set in a shape's own frame: origin (3,) and directions (N, 3)."""
    R, p = T_world_local[:3, :3], T_world_local[:3, 3]
    return R.T @ (np.asarray(origin, dtype=float) - p), dirs @ R


def cone_mask(center: np.ndarray, radius: float, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(N,) bool: rays from `origin` whose direction enters the sphere (centre (3,), radius m)."""
    oc = np.asarray(center, dtype=float) - np.asarray(origin, dtype=float)
    dist = float(np.linalg.norm(oc))
    if dist <= radius:
        return np.ones(len(dirs), dtype=bool)
    cos_half_angle = np.sqrt(1.0 - (radius / dist) ** 2)
    return dirs @ (oc / dist).astype(dirs.dtype) >= cos_half_angle


def _first_beyond(t_min: float, *candidates: np.ndarray) -> np.ndarray:
    """Elementwise smallest candidate distance above t_min (inf where none); NaN counts as none."""
    best = np.full(candidates[0].shape, NO_HIT)
    for t in candidates:
        ok = np.isfinite(t) & (t > t_min)
        best = np.where(ok & (t < best), t, best)
    return best


class Shape(ABC):
    """A closed surface with a bounding sphere (`bound_center` (3,), `bound_radius` m)."""

    bound_center: np.ndarray
    bound_radius: float

    @abstractmethod
    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        """Distance (N,) to the first surface beyond t_min along each ray, inf where none."""

    @abstractmethod
    def normal(self, points: np.ndarray) -> np.ndarray:
        """Outward unit normals (N, 3) at surface points (N, 3)."""


class Sphere(Shape):
    """A sphere: centre (3,) and radius (m)."""

    def __init__(self, center: np.ndarray, radius_m: float) -> None:
        self.bound_center = np.asarray(center, dtype=float)
        self.bound_radius = float(radius_m)

    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        oc = np.asarray(origin, dtype=float) - self.bound_center
        b = dirs @ oc
        disc = b * b - (oc @ oc - self.bound_radius**2)
        with np.errstate(invalid="ignore"):
            root = np.sqrt(disc)
        return _first_beyond(t_min, -b - root, -b + root)

    def normal(self, points: np.ndarray) -> np.ndarray:
        n = points - self.bound_center
        return n / np.linalg.norm(n, axis=1, keepdims=True)


class Cylinder(Shape):
    """A capped cylinder along z of its frame `T_world_local` (4, 4), from z0 to z1 (m)."""

    def __init__(self, T_world_local: np.ndarray, radius_m: float, z0: float, z1: float) -> None:
        self.T = np.asarray(T_world_local, dtype=float)
        self.radius = float(radius_m)
        self.z0, self.z1 = min(z0, z1), max(z0, z1)
        half = (self.z1 - self.z0) / 2
        self.bound_center = self.T[:3, :3] @ np.array([0.0, 0.0, self.z0 + half]) + self.T[:3, 3]
        self.bound_radius = float(np.hypot(half, self.radius))

    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        o, d = _local_rays(self.T, origin, dirs)
        a = d[:, 0] ** 2 + d[:, 1] ** 2
        b = 2 * (o[0] * d[:, 0] + o[1] * d[:, 1])
        c = o[0] ** 2 + o[1] ** 2 - self.radius**2
        with np.errstate(invalid="ignore", divide="ignore"):
            root = np.sqrt(b * b - 4 * a * c)
            sides = [(-b - root) / (2 * a), (-b + root) / (2 * a)]
            caps = [(z - o[2]) / d[:, 2] for z in (self.z0, self.z1)]
        out = []
        with np.errstate(invalid="ignore"):  # rays parallel to a cap or the axis: NaN, no hit
            for t in sides:
                z = o[2] + t * d[:, 2]
                out.append(np.where((z >= self.z0) & (z <= self.z1), t, NO_HIT))
            for t in caps:
                x, y = o[0] + t * d[:, 0], o[1] + t * d[:, 1]
                out.append(np.where(x * x + y * y <= self.radius**2, t, NO_HIT))
        return _first_beyond(t_min, *out)

    def normal(self, points: np.ndarray) -> np.ndarray:
        R, p = self.T[:3, :3], self.T[:3, 3]
        local = (points - p) @ R
        rho = np.hypot(local[:, 0], local[:, 1])
        side_gap = np.abs(rho - self.radius)
        cap_gap = np.minimum(np.abs(local[:, 2] - self.z0), np.abs(local[:, 2] - self.z1))
        n = np.zeros_like(local)
        on_side = side_gap <= cap_gap
        safe = np.maximum(rho, _PARALLEL)
        n[on_side, 0] = local[on_side, 0] / safe[on_side]
        n[on_side, 1] = local[on_side, 1] / safe[on_side]
        mid = (self.z0 + self.z1) / 2
        n[~on_side, 2] = np.sign(local[~on_side, 2] - mid)
        return n @ R.T


class ConvexPolyhedron(Shape):
    """The convex hull of points (K, 3) (m): the intersection of its faces' half-spaces."""

    def __init__(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        self.normals, plane_b = hull_planes(pts)  # n . x + b <= 0 inside, |n| = 1
        self.offsets = -plane_b
        self.bound_center = (pts.max(axis=0) + pts.min(axis=0)) / 2
        self.bound_radius = float(np.linalg.norm(pts - self.bound_center, axis=1).max())

    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        denom = dirs @ self.normals.T  # (N, F)
        num = self.offsets - self.normals @ np.asarray(origin, dtype=float)  # (F,)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / denom
        entering = denom < -_PARALLEL
        leaving = denom > _PARALLEL
        t_enter = np.where(entering, t, -np.inf).max(axis=1)
        t_exit = np.where(leaving, t, np.inf).min(axis=1)
        blocked = (~entering & ~leaving & (num < 0)).any(axis=1)
        ok = (t_enter <= t_exit) & ~blocked
        return _first_beyond(t_min, np.where(ok, t_enter, NO_HIT), np.where(ok, t_exit, NO_HIT))

    def normal(self, points: np.ndarray) -> np.ndarray:
        face = np.argmax(points @ self.normals.T - self.offsets, axis=1)
        return self.normals[face]


class TableTop(Shape):
    """The table's top face: the rectangle |x| <= half_x, |y| <= half_y of the plane z = 0 (m),
    seen from above."""

    def __init__(self, half_x_m: float, half_y_m: float) -> None:
        self.half = (float(half_x_m), float(half_y_m))
        self.bound_center = np.zeros(3)
        self.bound_radius = float(np.hypot(*self.half))

    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -origin[2] / dirs[:, 2]
        inside = (dirs[:, 2] < 0) & (t > t_min)
        inside &= np.abs(origin[0] + t * dirs[:, 0]) <= self.half[0]
        inside &= np.abs(origin[1] + t * dirs[:, 1]) <= self.half[1]
        return np.where(inside, t, NO_HIT)

    def normal(self, points: np.ndarray) -> np.ndarray:
        n = np.zeros_like(points)
        n[:, 2] = 1.0
        return n


class NeedleArc(Shape):
    """The needle: a wire of radius `wire_radius_m` along the arc of radius `radius_m` from angle 0
    (the tip) to `arc_rad` about z of `T_world_needle` (4, 4) (the needle frame of
    docs/conventions.md), its last `taper_m` of length (m) before the tip narrowing to a point."""

    def __init__(
        self,
        T_world_needle: np.ndarray,
        radius_m: float,
        wire_radius_m: float,
        arc_rad: float,
        taper_m: float,
    ) -> None:
        self.T = np.asarray(T_world_needle, dtype=float)
        self.radius, self.wire, self.arc = float(radius_m), float(wire_radius_m), float(arc_rad)
        self.taper = float(taper_m)
        angles = np.linspace(0.0, self.arc, 64)
        arc = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1) * self.radius
        centre = (arc.max(axis=0) + arc.min(axis=0)) / 2
        self._local_center = centre
        self.bound_center = self.T[:3, :3] @ centre + self.T[:3, 3]
        self.bound_radius = float(np.linalg.norm(arc - centre, axis=1).max() + self.wire)

    def centreline(self, count: int) -> np.ndarray:
        """`count` world points (count, 3) along the wire's centreline, tip to tail."""
        angles = np.linspace(0.0, self.arc, count)
        local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], 1) * self.radius
        return local @ self.T[:3, :3].T + self.T[:3, 3]

    def nearest_angle(self, local: np.ndarray) -> np.ndarray:
        """Arc angle (N,) (rad) of the centreline point nearest each needle-frame point (N, 3)."""
        a = np.mod(np.arctan2(local[:, 1], local[:, 0]), 2 * np.pi)
        past_tail = a - self.arc
        before_tip = 2 * np.pi - a
        return np.where(a <= self.arc, a, np.where(past_tail < before_tip, self.arc, 0.0))

    def wire_radius(self, angle_rad: np.ndarray) -> np.ndarray:
        """Wire radius (m) at arc angles (N,): tapered to a point over `taper_m` before the tip."""
        if self.taper <= 0:
            return np.full(np.shape(angle_rad), self.wire)
        along = angle_rad * self.radius / self.taper
        return self.wire * np.clip(TIP_RADIUS_FRACTION + (1 - TIP_RADIUS_FRACTION) * along, 0.0, 1.0)

    def _field(self, local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance-like field (N,) (m; negative inside) and nearest centreline points (N, 3)."""
        angle = self.nearest_angle(local)
        nearest = np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], 1) * self.radius
        return np.linalg.norm(local - nearest, axis=1) - self.wire_radius(angle), nearest

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Field (N,) (m) at world points (N, 3): about the distance to the wire's surface."""
        R, p = self.T[:3, :3], self.T[:3, 3]
        return self._field((points - p) @ R)[0]

    def hit(self, origin: np.ndarray, dirs: np.ndarray, t_min: float = 0.0) -> np.ndarray:
        o, d = _local_rays(self.T, origin, dirs)
        oc = o - self._local_center
        b = d @ oc
        disc = b * b - (oc @ oc - self.bound_radius**2)
        out = np.full(len(d), NO_HIT)
        live = np.flatnonzero(disc > 0)
        root = np.sqrt(disc[live])
        t = np.maximum(-b[live] - root, t_min)
        t_end = -b[live] + root
        # The wire lies in the slab |z| <= its radius of the needle's plane: march only there.
        dz, oz = d[live, 2], o[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            a_, b_ = (-self.wire - oz) / dz, (self.wire - oz) / dz
        flat = np.abs(dz) < _PARALLEL
        slab_lo = np.where(flat, np.where(abs(oz) <= self.wire, -np.inf, np.inf), np.minimum(a_, b_))
        slab_hi = np.where(flat, np.where(abs(oz) <= self.wire, np.inf, -np.inf), np.maximum(a_, b_))
        t, t_end = np.maximum(t, slab_lo), np.minimum(t_end, slab_hi)
        crosses = t < t_end
        live, t, t_end = live[crosses], t[crosses], t_end[crosses]
        for _ in range(MAX_STEPS):
            if not live.size:
                break
            field, _ = self._field(o + t[:, None] * d[live])
            done = field < HIT_TOLERANCE_M
            out[live[done]] = t[done]
            t = t + STEP_FRACTION * field
            keep = ~done & (t < t_end)
            live, t, t_end = live[keep], t[keep], t_end[keep]
        return out

    def normal(self, points: np.ndarray) -> np.ndarray:
        R, p = self.T[:3, :3], self.T[:3, 3]
        local = (points - p) @ R
        _, nearest = self._field(local)
        n = local - nearest
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), _PARALLEL)
        return n @ R.T


# Shapes grouped for culling: (centre (3,), radius m, member indices) each.
Clusters = list[tuple[np.ndarray, float, list[int]]]


def culling_clusters(shapes: tuple[Shape, ...]) -> Clusters:
    """Shapes grouped for culling: (centre (3,), radius, member indices); small shapes within
    `CLUSTER_M` of a cluster's first member share its test, large ones are tested alone."""
    groups: list[tuple[np.ndarray, list[int]]] = []
    for i, shape in enumerate(shapes):
        if shape.bound_radius < CLUSTER_M:
            for centre, members in groups:
                if members and np.linalg.norm(shape.bound_center - centre) < CLUSTER_M:
                    members.append(i)
                    break
            else:
                groups.append((shape.bound_center, [i]))
        else:
            groups.append((shape.bound_center, [i]))
    out = []
    for centre, members in groups:
        radius = max(
            np.linalg.norm(shapes[i].bound_center - centre) + shapes[i].bound_radius for i in members
        )
        out.append((centre, float(radius), members))
    return out


def _cone_candidates(
    spheres: list[tuple[np.ndarray, float]], origin: np.ndarray, dirs32: np.ndarray
) -> list[np.ndarray]:
    """For each sphere (centre (3,), radius m), the indices of the rays (float32 unit dirs (N, 3)
    from `origin`) that enter it; one matrix product tests them all."""
    axes = np.zeros((len(spheres), 3), np.float32)
    cos = np.full(len(spheres), -2.0, np.float32)  # rays from inside a sphere all enter it
    for k, (centre, radius) in enumerate(spheres):
        oc = centre - origin
        dist = float(np.linalg.norm(oc))
        if dist > radius:
            axes[k] = oc / dist
            cos[k] = np.sqrt(1.0 - (radius / dist) ** 2)
    found: list[list[np.ndarray]] = [[] for _ in spheres]
    for start in range(0, len(dirs32), _CULL_CHUNK):
        inside = axes @ dirs32[start : start + _CULL_CHUNK].T >= cos[:, None]
        for k in range(len(spheres)):
            found[k].append(np.flatnonzero(inside[k]) + start)
    return [np.concatenate(f) if f else np.zeros(0, np.int64) for f in found]


def cast(
    shapes: tuple[Shape, ...],
    origin: np.ndarray,
    dirs: np.ndarray,
    t_min: float = 0.0,
    clusters: Clusters | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """First hit of each ray (origin (3,), unit directions (N, 3)) among `shapes`: distance (N,)
    (m, inf where none) and the shape's index (N,) (-1 where none); `clusters`: the shapes'
    `culling_clusters`, if already made for them."""
    t_best = np.full(len(dirs), NO_HIT)
    index = np.full(len(dirs), -1, dtype=np.int64)
    origin = np.asarray(origin, dtype=float)
    dirs32 = dirs.astype(np.float32)
    clusters = culling_clusters(shapes) if clusters is None else clusters
    groups = _cone_candidates([(c, r) for c, r, _ in clusters], origin, dirs32)
    for (_, _, members), group in zip(clusters, groups, strict=True):
        if not group.size:
            continue
        candidates = (
            _cone_candidates(
                [(shapes[i].bound_center, shapes[i].bound_radius) for i in members], origin, dirs32[group]
            )
            if len(members) > 1
            else [np.arange(group.size)]
        )
        for i, local in zip(members, candidates, strict=True):
            rays = group[local]
            if not rays.size:
                continue
            t = shapes[i].hit(origin, dirs[rays], t_min)
            better = t < t_best[rays]
            t_best[rays[better]] = t[better]
            index[rays[better]] = i
    return t_best, index


def normals_at(shapes: tuple[Shape, ...], index: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Outward unit normals (N, 3) at surface points (N, 3) of the shapes `index` (N,) names."""
    n = np.zeros_like(points)
    for i in np.unique(index[index >= 0]):
        sel = index == i
        n[sel] = shapes[int(i)].normal(points[sel])
    return n
