"""`houston bench sim`: rendering, physics, reset and handover speed of the simulator."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from houston.server.datasets.open_loop_handover import open_loop_handover
from houston.sim.arm import sim_arm
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

__all__ = ["SimBenchResult", "bench_sim"]


@dataclass(frozen=True)
class SimBenchResult:
    """Figures of one benchmark run (milliseconds, steps/s, simulated seconds per wall second)."""

    render_ms: dict[str, float]
    physics_steps_per_s_held: float
    physics_steps_per_s_falling: float
    reset_ms: float
    handover_sim_s_per_wall_s: float
    handover_sim_s: float

    def lines(self, world: SimWorld) -> list[str]:
        """Human-readable report."""
        out = []
        for name, ms in self.render_ms.items():
            cam = world.cameras[name]
            out.append(f"render {name:13s} {cam.width}x{cam.height}: {ms:8.1f} ms (median)")
        out += [
            f"physics steps/s (needle held):    {self.physics_steps_per_s_held:10.0f}",
            f"physics steps/s (needle falling): {self.physics_steps_per_s_falling:10.0f}",
            f"reset: {self.reset_ms:.1f} ms",
            f"open-loop handover: {self.handover_sim_s:.2f} simulated s at "
            f"{self.handover_sim_s_per_wall_s:.1f} simulated s per wall s (no rendering)",
        ]
        return out


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(times)


def bench_sim(world: SimWorld, repeats: int = 3, steps: int = 2000) -> SimBenchResult:
    """Measure the simulator on `world` (its camera resolutions as configured)."""
    world.reset(0)
    render_ms = {name: _median_ms(partial(world.render, name), repeats) for name in world.cameras}
    t0 = time.perf_counter()
    world.step(steps)
    held = steps / (time.perf_counter() - t0)
    sim_arm(world, "PSM1").jaw_move(1.0)
    world.step(100)
    t0 = time.perf_counter()
    world.step(steps)
    falling = steps / (time.perf_counter() - t0)
    reset_ms = _median_ms(lambda: world.reset(3, seed=1), repeats)
    t0 = time.perf_counter()
    outcome = open_loop_handover(sim_rig(world), 0, seed=2)
    wall = time.perf_counter() - t0
    return SimBenchResult(render_ms, held, falling, reset_ms, outcome.sim_time_s / wall, outcome.sim_time_s)
