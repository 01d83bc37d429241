"""`houston bench perception`: the stereo RGB estimator and the depth baseline on fresh renders.

Scenes: the needle in a gripper on the bench, random start configuration and arm pose. Each
estimator looks at a window around the gripper's *kinematically* projected position (encoder
pose, so cable error shifts it as on the robot) and is scored against ground truth.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from houston.core.bench import ARM_NAMES
from houston.core.transforms import inv_T
from houston.core.windows import stereo_windows
from houston.perception.depth_baseline import depth_needle_state
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.evaluation import needle_errors, summarize
from houston.sim.arm import sim_arm
from houston.sim.stereo_depth import stereo_depth
from houston.sim.world import SimWorld


@dataclass(frozen=True)
class PerceptionBenchResult:
    """Summaries per method and per-stage timings (ms)."""

    methods: dict[str, dict[str, float]]
    timings_window_ms: dict[str, float]
    timings_full_ms: dict[str, float]
    scenes: int
    window: tuple[int, int]

    def lines(self) -> list[str]:
        """The report table."""
        out = [
            f"{self.scenes} scenes, window {self.window[0]}x{self.window[1]} around the kinematic gripper",
            f"{'method':24s} {'detected':>9s} {'<5 mm':>6s}"
            + "".join(f" {h:>17s}" for h in ("centre mm", "normal deg", "tip mm")),
            f"{'':24s} {'':>9s} {'':>6s}" + f" {'median':>8s} {'p90':>8s}" * 3,
        ]
        for name, s in self.methods.items():
            out.append(
                f"{name:24s} {s['detection_rate']:>8.0%} {s['correct_rate']:>6.0%} "
                f"{s['center_mm_median']:>8.2f} {s['center_mm_p90']:>8.2f} "
                f"{s['normal_deg_median']:>8.2f} {s['normal_deg_p90']:>8.2f} "
                f"{s['tip_mm_median']:>8.2f} {s['tip_mm_p90']:>8.2f}"
            )
        for label, timings in (
            ("window pair", self.timings_window_ms),
            ("1280x720 pair", self.timings_full_ms),
        ):
            stages = ", ".join(f"{k} {v:.1f}" for k, v in timings.items())
            out.append(f"time per {label} (ms, median): {stages}")
        return out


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
    window: tuple[int, int] = (256, 192),
    progress: bool = True,
) -> PerceptionBenchResult:
    """Run the stereo RGB estimators (timing the first) and the depth baseline on `scenes` fresh
    bench renders."""
    rng = np.random.default_rng(seed)
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    T_left_world = inv_T(left.T_world_camera)
    errors: dict[str, list] = {name: [] for name in estimators} | {"depth-based": []}
    estimator = next(iter(estimators.values()))
    timings: list[dict[str, float]] = []
    for _ in tqdm(range(scenes), desc="bench perception", disable=not progress, unit="scene"):
        giver = _scene(world, rng)
        arm = sim_arm(world, giver)
        T_left_tool = T_left_world @ arm.measured_cp()
        rcm_left = (T_left_world @ arm.T_world_base)[:3, 3]
        roi_l, roi_r = stereo_windows(left.info, right.info, T_left_tool[:3, 3], *window)
        info_l, info_r = left.info.window(roi_l), right.info.window(roi_r)
        T_left_needle = T_left_world @ world.T_world_needle()
        radius = world.needle.radius_m
        rgb_l, rgb_r = world.render_model(left, roi_l).rgb, world.render_model(right, roi_r).rgb
        for name, each in estimators.items():
            state = each.estimate(rgb_l, rgb_r, info_l, info_r, radius, gripper=T_left_tool[:3, 3])
            if state.found:
                errors[name].append(needle_errors(state, T_left_needle, radius))
        timings.append(estimator.last_timings_ms)
        depth = stereo_depth(world, roi_l)
        baseline = depth_needle_state(depth, info_l, T_left_tool, rcm_left, radius)
        if baseline.found:
            errors["depth-based"].append(needle_errors(baseline, T_left_needle, radius))
    world.reset(0)
    full_l, full_r = world.render("stereo_left").rgb, world.render("stereo_right").rgb
    full_timings = []
    for _ in range(2):
        t0 = time.perf_counter()
        estimator.estimate(full_l, full_r, left.info, right.info, world.needle.radius_m)
        full_timings.append(dict(estimator.last_timings_ms, wall=(time.perf_counter() - t0) * 1e3))
    median = {k: statistics.median(t[k] for t in timings) for k in timings[0]}
    full = {k: statistics.median(t[k] for t in full_timings) for k in full_timings[0] if k != "wall"}
    return PerceptionBenchResult(
        {name: summarize(errs, scenes) for name, errs in errors.items()}, median, full, scenes, window
    )
