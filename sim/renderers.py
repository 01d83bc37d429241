"""The renderers of the bench, by name: one registry that every caller looks a renderer up in
(`SimWorld` too, for its look's renderer, unless it is given one). Each is a
`houston.sim.render_interface.Renderer`, drawing a world through that module's protocols.

- "pybullet": the simulator's own (pybullet's TinyRenderer through `SimWorld.render_model`), what
  perception is trained on; its appearance is the world's `PybulletAppearance` (set by `SimWorld.reset`).
- "raycast": `houston.sim.raycast`, a second renderer that shares no code with it, for testing
  perception on images it never saw; its appearance is drawn from the scene seed over wide ranges
  (`RaycastConfig`: drapes, lamps, clutter, camera effects).
- "raycast-bench": the same renderer with its ranges narrowed to the bench's own appearance
  (`BENCH_APPEARANCE`), which tells an unseen renderer's cost from an unseen appearance's.
"""

from __future__ import annotations

from collections.abc import Callable

from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.sim.look import PYBULLET, RAYCAST, RAYCAST_BENCH
from houston.sim.pinhole import CameraModel
from houston.sim.raycast.appearance import BENCH_APPEARANCE
from houston.sim.raycast.renderer import RaycastRenderer
from houston.sim.render_interface import DrawnWorld, Renderer, RenderResult

__all__ = ["ALL_RENDERERS", "RENDERERS", "PybulletRenderer", "make_renderer", "renderer_names"]


class PybulletRenderer:
    """pybullet's TinyRenderer, as the world's `render_model` uses it; `seed` is not used (the appearance
    is the world's `PybulletAppearance`), nor is `frame` (it draws no noise)."""

    name = PYBULLET

    def render(
        self,
        world: DrawnWorld,
        model: CameraModel,
        roi: Roi | None = None,
        seed: int = 0,
        frame: int | None = None,
    ) -> RenderResult:
        return world.render_model(model, roi)


# Keyed by `houston.sim.look.RENDERER_NAMES`, in its order.
RENDERERS: dict[str, Callable[[], Renderer]] = {
    PYBULLET: PybulletRenderer,
    RAYCAST: RaycastRenderer,
    RAYCAST_BENCH: lambda: RaycastRenderer(BENCH_APPEARANCE, name=RAYCAST_BENCH),
}


def make_renderer(name: str) -> Renderer:
    """A new renderer `name` (a `RENDERERS` key)."""
    try:
        factory = RENDERERS[name]
    except KeyError:
        raise ConfigError(f"renderer: unknown {name!r}; expected one of {sorted(RENDERERS)}") from None
    return factory()


ALL_RENDERERS = "all"


def renderer_names(choice: str) -> tuple[str, ...]:
    """The renderers a choice names: `ALL_RENDERERS` for every one, else the one `RENDERERS` key."""
    if choice == ALL_RENDERERS:
        return tuple(RENDERERS)
    if choice not in RENDERERS:
        raise ConfigError(
            f"renderer: unknown {choice!r}; expected {ALL_RENDERERS} or one of {sorted(RENDERERS)}"
        )
    return (choice,)
