"""`Look`: which renderer draws every camera read of a simulator, and the seed that fixes a
randomising renderer's appearance; the lab benches are named looks of the ray caster.

A lab bench stand-in is one fixed look of `houston.sim.raycast` (which shares no code with
pybullet): its drape, lamps, clutter, materials and camera effects are drawn once from the ray
caster's ranges by the look's seed and stay put, as a real bench's do; the sensor noise changes
from frame to frame. Nothing trains on a lab look except through the lab workflow (snapshots,
masks labelled in the console, fine-tuning, demonstrations collected on it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import tyro

from houston.core.errors import ConfigError

__all__ = ["LABS", "LAB_A", "LAB_B", "PYBULLET", "RENDERER_NAMES", "Look", "RendererName"]

PYBULLET = "pybullet"  # the simulator's own renderer, what perception is trained on
RAYCAST = "raycast"  # the ray caster over its full ranges: what a lab look is drawn from
RAYCAST_BENCH = "raycast-bench"  # the ray caster narrowed to the bench's own appearance
# The renderers' names (`houston.sim.renderers.RENDERERS` is keyed by them).
RENDERER_NAMES = (PYBULLET, RAYCAST, RAYCAST_BENCH)
RendererName = Literal[RENDERER_NAMES]  # type: ignore[valid-type]

# Lab A: the bench the lab workflow is fine-tuned and evaluated on. Lab B: used only to check
# that the same workflow, run afresh, carries to another bench. Seeds of the ray caster's looks.
LAB_A_SEED = 11
LAB_B_SEED = 23


@dataclass(frozen=True)
class Look:
    """The renderer of every camera read and, for the ray caster, the seed of its fixed look."""

    renderer: RendererName = PYBULLET
    """the cameras' renderer: pybullet (perception's training look), raycast (a lab bench) or raycast-bench"""
    seed: Annotated[
        int,
        tyro.conf.arg(
            name="look",
            help=f"seed of the ray caster's fixed look, an integer >= 0 (lab A: {LAB_A_SEED}, "
            f"lab B: {LAB_B_SEED}); unused by pybullet",
        ),
    ] = LAB_A_SEED

    def __post_init__(self) -> None:
        if self.renderer not in RENDERER_NAMES:
            choices = ", ".join(RENDERER_NAMES)
            raise ConfigError(f"--renderer: unknown {self.renderer!r}; expected one of {choices}")
        if self.seed < 0:
            raise ConfigError(f"--look must be >= 0, got {self.seed}")

    @property
    def is_pybullet(self) -> bool:
        return self.renderer == PYBULLET

    def argv(self) -> list[str]:
        """The options that give a child command (`houston sim`) this look."""
        return [] if self.is_pybullet else ["--renderer", self.renderer, "--look", str(self.seed)]

    def __str__(self) -> str:
        return self.renderer if self.is_pybullet else f"{self.renderer} look {self.seed}"


LAB_A = Look(RAYCAST, LAB_A_SEED)
LAB_B = Look(RAYCAST, LAB_B_SEED)
LABS: dict[str, Look] = {"lab A": LAB_A, "lab B": LAB_B}
