"""The controller wired to the in-process simulator: observer and handover controller."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from houston.control.handover import GraspCorrection, HandoverController, HandoverEvent
from houston.control.needle_observer import NeedleObserver, Observer
from houston.core.interfaces import Camera
from houston.perception.estimator import StereoNeedleEstimator
from houston.perception.segnet import Segmenter
from houston.sim.arm import sim_arms
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld


def sim_cameras(world: SimWorld) -> dict[str, SimCamera]:
    """Every camera of the world behind the camera interface."""
    return {name: SimCamera(world, name) for name in world.cameras}


def sim_observer(
    world: SimWorld, cameras: Mapping[str, Camera] | None = None, segmenter: Segmenter | None = None
) -> NeedleObserver:
    """The needle observer on the world's stereo pair (shipped segmentation weights by default)."""
    cameras = cameras or sim_cameras(world)
    return NeedleObserver(
        cameras["stereo_left"],
        cameras["stereo_right"],
        StereoNeedleEstimator(segmenter or Segmenter()),
        world.needle.radius_m,
    )


def sim_handover_controller(
    world: SimWorld,
    observer: Observer,
    correction: GraspCorrection | None = None,
    on_event: Callable[[HandoverEvent], None] | None = None,
    hold_observer: Observer | None = None,
) -> HandoverController:
    """A handover controller on the world's two arms (the controller sees only interfaces)."""
    return HandoverController(
        sim_arms(world),
        {name: world.arms[name].home for name in world.arms},
        observer,
        world.kinematics,
        np.array(world.bench.world.workspace_center_m),
        world.cameras["stereo_left"].T_world_camera[:3, 3],
        correction,
        on_event=on_event,
        hold_observer=hold_observer,
    )
