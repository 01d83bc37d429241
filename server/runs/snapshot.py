"""Render a camera of the bench to an image file (camera placement checks, README picture)."""

from __future__ import annotations

from pathlib import Path

import cv2

from houston.core.dh import LND_JAW
from houston.core.errors import HoustonError
from houston.server.runs.scripted import ScriptedHandoverConfig
from houston.server.runs.scripted import present as present_needle
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


def render_snapshot(
    world: SimWorld,
    out: Path,
    camera: str,
    config_id: int = 0,
    giver: str = "PSM1",
    needle_id: int = 1,
    present: bool = True,
) -> None:
    """Reset to a configuration, optionally present the needle, and write `camera`'s view."""
    if camera not in world.cameras:
        raise HoustonError(f"unknown camera {camera!r}; expected one of {sorted(world.cameras)}")
    world.reset(config_id, needle_id=needle_id, giver=giver)
    if present:
        T_jaw_n = T_jaw_needle(StartConfiguration.from_id(config_id), world.needle, LND_JAW.grip_depth_m)
        present_needle(sim_rig(world), giver, T_jaw_n, ScriptedHandoverConfig())
    rgb = world.render(camera).rgb
    if not cv2.imwrite(str(out), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise HoustonError(f"cannot write image {out}")
