"""`houston bench perception`: the stereo RGB estimator and the depth baseline on fresh renders.

Scenes: the needle in a gripper on the bench, random start configuration and arm pose, and as
many more with the needle taken away (false positives). Each estimator looks at a window around
the gripper's *kinematically* projected position (encoder pose, so cable error shifts it as on
the robot) and is scored against ground truth. Every scene is drawn by each renderer named
(`houston.sim.renderers`: pybullet's, which perception was trained on, and the independent ray
caster), so the table shows what a renderer perception never saw costs. Detection rates count
the scenes whose needle is not seen edge-on (`EDGE_ON_DEG`).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from houston.core.bench import ARM_NAMES
from houston.core.needle_state import NeedleState
from houston.core.transforms import inv_T
from houston.core.windows import GRIPPER_WINDOW_PX, stereo_windows
from houston.perception.coarse_fine import full_frame_segmenter
from houston.perception.depth_baseline import depth_needle_state
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.evaluation import (
    RELIABLE_MM,
    NeedleErrors,
    ReliabilityRow,
    needle_errors,
    reliability,
    summarize,
)
from houston.sim.arm import sim_arm
from houston.sim.datagen import HIDDEN_NEEDLE_POSE
from houston.sim.renderers import make_renderer
from houston.sim.sgbm import StereoDepthConfig, depth_from_strips, matching_strip
from houston.sim.world import SimWorld

__all__ = ["EDGE_ON_DEG", "PerceptionBenchResult", "bench_perception", "seen_edge_on"]

EDGE_ON_DEG = 15.0  # a needle whose plane is within this of the line of sight is seen edge-on


@dataclass(frozen=True)
class PerceptionBenchResult:
    """Per method and renderer, `summarize`'s figures over the scenes not seen edge-on plus
    `false_positives` (count) and `false_positive_rate` on the empty scenes; per-stage timings
    of the first estimator (ms, median) on windows and on the 1280x720 pair (its segmentation
    coarse-to-fine there, as full frames run it); render times per
    renderer (ms: median per window image, and one 1280x720 pair of a fresh scene)."""

    methods: dict[str, dict[str, dict[str, float]]]
    timings_window_ms: dict[str, float]
    timings_full_ms: dict[str, float]
    render_ms: dict[str, dict[str, float]]
    scenes: int
    edge_on: int
    empty_scenes: int
    window: tuple[int, int]
    reliability: dict[str, dict[str, list[ReliabilityRow]]] = field(default_factory=dict)

    def reliability_lines(self) -> list[str]:
        """Per stereo RGB method and renderer, the reliability table: of the answers given
        confidence >= c, how many, the share within RELIABLE_MM of the truth, the ghosts."""
        out = [
            "reliability (answers with confidence >= c: count, share with the centre within"
            f" {RELIABLE_MM:g} mm, ghosts on the empty scenes):"
        ]
        for name, by_renderer in self.reliability.items():
            for renderer, rows in by_renderer.items():
                cells = "  ".join(
                    f">={r.threshold:.1f}: {r.answers} {r.right_share:.0%} {r.false_positives}"
                    if r.answers
                    else f">={r.threshold:.1f}: 0"
                    for r in rows
                )
                out.append(f"  {name} / {renderer}: {cells}")
        return out

    def lines(self) -> list[str]:
        """The report table."""
        rw = max(len("renderer"), *(len(r) for by in self.methods.values() for r in by))
        out = [
            f"{self.scenes} scenes ({self.edge_on} seen within {EDGE_ON_DEG:.0f}° of edge-on, left out of the"
            f" rates) and {self.empty_scenes} without a needle; window {self.window[0]}x{self.window[1]}"
            " around the kinematic gripper",
            f"{'method':24s} {'renderer':{rw}s} {'detected':>8s} {'<5 mm':>6s}"
            + "".join(f" {h:>17s}" for h in ("centre mm", "normal deg", "tip mm"))
            + f" {'false pos':>10s}",
            f"{'':24s} {'':{rw}s} {'':>8s} {'':>6s}"
            + f" {'median':>8s} {'p90':>8s}" * 3
            + f" {'(empty)':>10s}",
        ]
        for name, by_renderer in self.methods.items():
            for i, (renderer, s) in enumerate(by_renderer.items()):
                fp = f"{int(s['false_positives'])}/{self.empty_scenes}"
                out.append(
                    f"{name if i == 0 else '':24s} {renderer:{rw}s} "
                    f"{s['detection_rate']:>8.0%} {s['correct_rate']:>6.0%} "
                    f"{s['center_mm_median']:>8.2f} {s['center_mm_p90']:>8.2f} "
                    f"{s['normal_deg_median']:>8.2f} {s['normal_deg_p90']:>8.2f} "
                    f"{s['tip_mm_median']:>8.2f} {s['tip_mm_p90']:>8.2f} {fp:>10s}"
                )
        for label, timings in (
            ("window pair", self.timings_window_ms),
            ("1280x720 pair (coarse-to-fine)", self.timings_full_ms),
        ):
            stages = ", ".join(f"{k} {v:.1f}" for k, v in timings.items())
            out.append(f"time per {label} (ms, median): {stages}")
        renders = ", ".join(
            f"{name} {t['window']:.0f} per window image, {t['full_pair']:.0f} per 1280x720 pair"
            for name, t in self.render_ms.items()
        )
        out.append(f"render time (ms, a new scene's set-up included): {renders}")
        return out + self.reliability_lines()


@dataclass
class _Tally:
    """One method's answers on one renderer's images, as they come."""

    errors: list[NeedleErrors] = field(default_factory=list)
    attempts: int = 0
    answers: list[tuple[float, bool, bool]] = field(default_factory=list)
    """(confidence, centre within RELIABLE_MM, on an empty scene) of every answer"""

    @property
    def false_positives(self) -> int:
        """Answers on scenes without a needle."""
        return sum(ghost for _, _, ghost in self.answers)

    def add(self, state: NeedleState, scene: str, T_left_needle: np.ndarray, radius_m: float) -> None:
        if scene == "empty":
            if state.found:
                self.answers.append((state.confidence, False, True))
        elif scene == "visible":
            self.attempts += 1
            if state.found:
                errors = needle_errors(state, T_left_needle, radius_m)
                self.errors.append(errors)
                self.answers.append((state.confidence, errors.center_mm <= RELIABLE_MM, False))

    def summary(self, empty_scenes: int) -> dict[str, float]:
        return summarize(self.errors, self.attempts) | {
            "false_positives": float(self.false_positives),
            "false_positive_rate": self.false_positives / max(empty_scenes, 1),
        }


def seen_edge_on(T_camera_needle: np.ndarray, limit_deg: float = EDGE_ON_DEG) -> bool:
    """Whether the line of sight to the needle's centre lies within `limit_deg` of its plane
    (pose (4, 4) in a camera's optical frame)."""
    sight = T_camera_needle[:3, 3] / np.linalg.norm(T_camera_needle[:3, 3])
    return bool(abs(float(sight @ T_camera_needle[:3, 2])) < np.sin(np.deg2rad(limit_deg)))


def _scene(world: SimWorld, rng: np.random.Generator) -> str:
    giver = ARM_NAMES[int(rng.integers(2))]
    world.reset(int(rng.integers(28)), seed=int(rng.integers(1 << 30)), giver=giver)
    home = world.arms[giver].home
    world.teleport_arm(giver, home + rng.uniform(-1, 1, 6) * np.array([0.2, 0.15, 0.01, np.pi, 0.6, 0.6]))
    return giver


def bench_perception(
    world: SimWorld,
    estimators: dict[str, StereoNeedleEstimator],
    scenes: int = 40,
    seed: int = 0,
    window: tuple[int, int] = GRIPPER_WINDOW_PX,
    progress: bool = True,
    renderers: tuple[str, ...] = ("pybullet",),
    empty_scenes: int = 30,
) -> PerceptionBenchResult:
    """Run the stereo RGB estimators (timing the first) and the depth baseline on `scenes` fresh
    bench scenes and `empty_scenes` without a needle, each drawn by every renderer named (the
    same scene states for all; a renderer that randomises its look draws it from the scene)."""
    drawers = {name: make_renderer(name) for name in renderers}
    rng = np.random.default_rng(seed)
    look_rng = np.random.default_rng([seed, 1])
    depth_cfg = StereoDepthConfig()
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    T_left_world = inv_T(left.T_world_camera)
    methods = [*estimators, "depth-based"]
    tallies = {m: {r: _Tally() for r in drawers} for m in methods}
    estimator = next(iter(estimators.values()))
    timings: list[dict[str, float]] = []
    render_ms: dict[str, list[float]] = {r: [] for r in drawers}
    edge_on = 0
    for i in tqdm(range(scenes + empty_scenes), desc="bench perception", disable=not progress, unit="scene"):
        giver = _scene(world, rng)
        look_seed = int(look_rng.integers(1 << 30))
        if i >= scenes:
            world.place_needle(HIDDEN_NEEDLE_POSE)
        arm = sim_arm(world, giver)
        T_left_tool = T_left_world @ arm.measured_cp()
        rcm_left = (T_left_world @ arm.T_world_base)[:3, 3]
        roi_l, roi_r = stereo_windows(left.info, right.info, T_left_tool[:3, 3], *window)
        info_l, info_r = left.info.window(roi_l), right.info.window(roi_r)
        T_left_needle = T_left_world @ world.T_world_needle()
        radius = world.needle.radius_m
        kind = "empty" if i >= scenes else "edge-on" if seen_edge_on(T_left_needle) else "visible"
        edge_on += kind == "edge-on"
        for rname, drawer in drawers.items():
            t0 = time.perf_counter()
            rgb_l = drawer.render(world, left, roi_l, look_seed).rgb
            rgb_r = drawer.render(world, right, roi_r, look_seed).rgb
            render_ms[rname].append((time.perf_counter() - t0) / 2 * 1e3)
            for name, each in estimators.items():
                state = each.estimate(rgb_l, rgb_r, info_l, info_r, radius, gripper=T_left_tool[:3, 3])
                tallies[name][rname].add(state, kind, T_left_needle, radius)
                if each is estimator and rname == renderers[0]:
                    timings.append(estimator.last_timings_ms)
            strip = matching_strip(roi_l, depth_cfg)
            strip_l = drawer.render(world, left, strip, look_seed).rgb
            strip_r = drawer.render(world, right, strip, look_seed).rgb
            depth = depth_from_strips(strip_l, strip_r, roi_l, strip, left.fx, -right.tx_m, depth_cfg)
            baseline = depth_needle_state(depth, info_l, T_left_tool, rcm_left, radius)
            tallies["depth-based"][rname].add(baseline, kind, T_left_needle, radius)
    world.reset(0)
    full_render: dict[str, float] = {}
    for rname, drawer in drawers.items():
        t0 = time.perf_counter()
        drawer.render(world, left, None, seed)
        drawer.render(world, right, None, seed)
        full_render[rname] = (time.perf_counter() - t0) * 1e3
    full_l, full_r = world.render("stereo_left").rgb, world.render("stereo_right").rgb
    full_estimator = StereoNeedleEstimator(full_frame_segmenter(estimator.segment), estimator.config)
    full_timings = []
    for _ in range(2):
        t0 = time.perf_counter()
        full_estimator.estimate(full_l, full_r, left.info, right.info, world.needle.radius_m)
        full_timings.append(dict(full_estimator.last_timings_ms, wall=(time.perf_counter() - t0) * 1e3))
    median = {k: statistics.median(t[k] for t in timings) for k in timings[0]} if timings else {}
    full = {k: statistics.median(t[k] for t in full_timings) for k in full_timings[0] if k != "wall"}
    renders = {r: {"window": statistics.median(render_ms[r]), "full_pair": full_render[r]} for r in drawers}
    summaries = {m: {r: tallies[m][r].summary(empty_scenes) for r in drawers} for m in methods}
    tables = {m: {r: reliability(tallies[m][r].answers) for r in drawers} for m in estimators}
    return PerceptionBenchResult(
        summaries, median, full, renders, scenes, edge_on, empty_scenes, window, tables
    )
