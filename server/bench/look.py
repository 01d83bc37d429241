"""`houston bench look`: what a trial costs on a lab bench stand-in (a ray-cast look) against the
same trials drawn by pybullet: wall time per trial, camera reads and the time spent drawing them,
idle and beside CPU-bound processes, against the target (a lab trial within `WALL_RATIO_TARGET`
times a pybullet trial's wall time, mean over the same trials)."""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any

from houston.server.bench.cpu_load import cpu_hogs
from houston.server.bench.target import Target
from houston.sim.look import Look
from houston.sim.world import SimOptions, SimWorld

__all__ = ["WALL_RATIO_TARGET", "LookBenchResult", "LookTimes", "bench_look"]

WALL_RATIO_TARGET = 3.0


@dataclass(frozen=True)
class LookTimes:
    """One look's trials under one load: wall s per trial, camera reads per trial, the wall s
    spent drawing them per trial, and the successes."""

    look: Look
    hogs: int
    wall_s: tuple[float, ...]
    reads: tuple[int, ...]
    draw_s: tuple[float, ...]
    successes: int

    @property
    def mean_wall_s(self) -> float:
        return statistics.fmean(self.wall_s)

    def line(self) -> str:
        n = len(self.wall_s)
        per_read = 1e3 * sum(self.draw_s) / max(sum(self.reads), 1)
        return (
            f"{self.look!s:20s} {self.hogs:4d} {n:7d} {self.successes:5d} "
            f"{self.mean_wall_s:9.2f} {statistics.median(self.wall_s):9.2f} {max(self.wall_s):8.2f} "
            f"{statistics.fmean(self.reads):7.1f} {per_read:9.1f}"
        )


HEADER = "look                 hogs  trials  done  wall mean  median s    max s   reads  ms/read"


@dataclass(frozen=True)
class LookBenchResult:
    """Every (look, load) row; the first look is the baseline the others are held to."""

    rows: tuple[LookTimes, ...]

    def targets(self) -> list[Target]:
        out = []
        for hogs in sorted({r.hogs for r in self.rows}):
            rows = [r for r in self.rows if r.hogs == hogs]
            base = rows[0]
            for row in rows[1:]:
                ratio = row.mean_wall_s / base.mean_wall_s
                out.append(
                    Target(
                        f"a trial on {row.look} <= {WALL_RATIO_TARGET:g}x its wall time on {base.look}"
                        f" ({hogs} hogs)",
                        f"{ratio:.2f}x ({row.mean_wall_s:.2f} s against {base.mean_wall_s:.2f} s)",
                        ratio <= WALL_RATIO_TARGET,
                    )
                )
        return out

    def lines(self) -> list[str]:
        return [HEADER, *(r.line() for r in self.rows), *(t.line() for t in self.targets())]


class _CountedWorld:
    """Counts a world's camera reads and the wall time spent drawing them."""

    def __init__(self, world: SimWorld) -> None:
        self.reads = 0
        self.draw_s = 0.0
        draw = world.render

        def render(camera: str, roi: Any = None) -> Any:
            t0 = time.perf_counter()
            try:
                return draw(camera, roi)
            finally:
                self.reads += 1
                self.draw_s += time.perf_counter() - t0

        world.render = render  # type: ignore[method-assign]


def _trials(look: Look, configs: tuple[int, ...], method: str, seed: int, hogs: int) -> LookTimes:
    from houston.server.eval.trial import run_trial

    world = SimWorld(options=SimOptions(look=look))
    # Untimed: the first trial of a process opens the networks and draws the look's still layer,
    # as an evaluation worker does once for the hundreds of trials it runs.
    run_trial(world, configs[0], "PSM1", method, 1, seed, 1)
    counted = _CountedWorld(world)
    wall, reads, draws, done = [], [], [], 0
    for config in configs:
        for giver in ("PSM1", "PSM2"):
            counted.reads, counted.draw_s = 0, 0.0
            t0 = time.perf_counter()
            outcome = run_trial(world, config, giver, method, 1, seed, 1)
            wall.append(time.perf_counter() - t0)
            reads.append(counted.reads)
            draws.append(counted.draw_s)
            done += bool(outcome.success)
    world.close()
    return LookTimes(look, hogs, tuple(wall), tuple(reads), tuple(draws), done)


def bench_look(
    looks: tuple[Look, ...], configs: tuple[int, ...], method: str, seed: int, hogs: int
) -> LookBenchResult:
    """The same single handovers (each configuration, each arm giving) in every look, idle and,
    if `hogs` > 0, beside that many CPU-bound processes, after one untimed trial per look;
    `looks[0]` is the baseline."""
    rows = []
    for load in (0, hogs) if hogs else (0,):
        with cpu_hogs(load):
            rows += [_trials(look, configs, method, seed, load) for look in looks]
    return LookBenchResult(tuple(rows))
