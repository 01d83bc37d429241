"""The rectified-pair check (`houston.perception.stereo_check`) on whole stereo frames of fresh
bench scenes, per renderer: how many correctly rectified pairs it refuses (false refusals: the
target is none) or only warns about, and how many of the same pairs it refuses swapped, and
with the right image moved `ROW_FAULT_PX` rows (true refusals: the target is all). pybullet's
scenes draw a random drape appearance each (`random_pybullet_appearance`: gridded, checkered,
striped and woven drapes among them), the ray caster's its random ranges or the bench's own."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from houston.core.bench import ARM_NAMES
from houston.core.errors import CalibrationError
from houston.perception.stereo_check import MAX_ROW_SHIFT_PX, PairShift, check_rectified_pair
from houston.server.bench.target import Target
from houston.sim.pybullet_appearance import random_pybullet_appearance
from houston.sim.renderers import make_renderer
from houston.sim.world import SimWorld

__all__ = ["ROW_FAULT_PX", "RectificationCounts", "bench_rectification", "rectification_lines"]

# How far (px) the right image is moved down for the unrectified case: beyond MAX_ROW_SHIFT_PX.
ROW_FAULT_PX = 3


@dataclass(frozen=True)
class RectificationCounts:
    """Per renderer, over `pairs` rectified whole-frame pairs: refused (false refusals), passed
    with a warning, and refused (true refusals) or only warned about when swapped or moved
    ROW_FAULT_PX rows; `unnoticed`: a line for each faulty pair that was neither (its scene and
    what the check measured)."""

    renderer: str
    pairs: int
    refused: int
    warned: int
    swapped_refused: int
    rows_refused: int
    swapped_warned: int = 0
    rows_warned: int = 0
    unnoticed: tuple[str, ...] = ()

    def targets(self) -> list[Target]:
        """The promises: no rectified pair refused; every swapped or unrectified one refused, and
        none of them passed without a warning."""
        faults = 2 * self.pairs
        caught = self.swapped_refused + self.rows_refused
        noticed = caught + self.swapped_warned + self.rows_warned
        return [
            Target(
                f"{self.renderer}: rectified pairs refused = 0",
                f"{self.refused}/{self.pairs}",
                self.refused == 0,
            ),
            Target(
                f"{self.renderer}: swapped or {ROW_FAULT_PX} px off-row pairs refused = all",
                f"{caught}/{faults}",
                caught == faults,
            ),
            Target(
                f"{self.renderer}: faulty pairs refused or warned = all",
                f"{noticed}/{faults}",
                noticed == faults,
            ),
        ]

    def line(self) -> str:
        faults = (
            f"{refused:>5d}/{self.pairs:<4d} {warned:>4d}"
            for refused, warned in (
                (self.swapped_refused, self.swapped_warned),
                (self.rows_refused, self.rows_warned),
            )
        )
        return f"{self.renderer:14s} {self.pairs:>5d} {self.refused:>8d} {self.warned:>7d}  " + "  ".join(
            faults
        )


def _refused(rgb_left: np.ndarray, rgb_right: np.ndarray) -> tuple[bool, bool, PairShift | None]:
    """(refused, warned, the shift measured where it passed) of one pair."""
    try:
        shift = check_rectified_pair(rgb_left, rgb_right)
    except CalibrationError:
        return True, False, None
    return False, bool(shift.warning), shift


def bench_rectification(
    world: SimWorld, renderers: tuple[str, ...], scenes: int, seed: int = 0, progress: bool = True
) -> list[RectificationCounts]:
    """Counts per renderer over `scenes` fresh scenes (start configuration, seed, giver and, on
    pybullet, the drape's appearance drawn from `seed`)."""
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    out = []
    for name in renderers:
        drawer = make_renderer(name)
        rng = np.random.default_rng([seed, 2])
        tally = dict.fromkeys(("refused", "warned", "swapped", "swapped_warned", "rows", "rows_warned"), 0)
        unnoticed = []
        for scene in tqdm(range(scenes), desc=f"rectification {name}", disable=not progress, unit="pair"):
            giver = ARM_NAMES[int(rng.integers(len(ARM_NAMES)))]
            appearance = random_pybullet_appearance(rng)
            world.reset(int(rng.integers(28)), seed=int(rng.integers(1 << 30)), giver=giver, style=appearance)
            scene_seed = int(rng.integers(1 << 30))
            rgb_l = drawer.render(world, left, None, scene_seed).rgb
            rgb_r = drawer.render(world, right, None, scene_seed).rgb
            refused, warned, _ = _refused(rgb_l, rgb_r)
            tally["refused"] += refused
            tally["warned"] += warned
            faults = (("swapped", (rgb_r, rgb_l)), ("rows", (rgb_l, np.roll(rgb_r, ROW_FAULT_PX, axis=0))))
            for fault, (a, b) in faults:
                caught, warned, shift = _refused(a, b)
                tally[fault] += caught
                tally[f"{fault}_warned"] += warned
                if shift is not None and not warned:
                    unnoticed.append(f"{name} scene {scene} {fault}: passed unnoticed, {shift}")
        out.append(
            RectificationCounts(
                name,
                scenes,
                tally["refused"],
                tally["warned"],
                tally["swapped"],
                tally["rows"],
                tally["swapped_warned"],
                tally["rows_warned"],
                tuple(unnoticed),
            )
        )
    world.reset(0)
    return out


def rectification_lines(counts: list[RectificationCounts]) -> list[str]:
    """The table and its targets."""
    head = (
        f"rectification check on whole frames (refuses rows off > {MAX_ROW_SHIFT_PX:g} px or a swap only"
        " when sure; warns otherwise):"
    )
    rows = f"rows+{ROW_FAULT_PX}"
    out = [
        head,
        f"{'':14s} {'':>5s} {'rectified':>16s}  {'swapped':>15s}  {rows:>15s}",
        f"{'renderer':14s} {'pairs':>5s} {'refused':>8s} {'warned':>7s}"
        + f"  {'refused':>10s} {'warned':>4s}" * 2,
    ]
    out += [c.line() for c in counts]
    out += [line for c in counts for line in c.unnoticed]
    out += [t.line() for c in counts for t in c.targets()]
    return out
