"""The in-process simulator as a rig: its arms behind the safety layer, its cameras, the stereo
camera's own depth, the simulator's services and its clock (looks step the world)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from houston.core.interfaces import Camera
from houston.core.rig import Rig
from houston.sim.arm import sim_arms
from houston.sim.clock import SimClock
from houston.sim.sim_camera import SimCamera
from houston.sim.sim_control import InProcessSimControl
from houston.sim.stereo_depth import StereoDepthCamera
from houston.sim.world import SimWorld

__all__ = ["sim_cameras", "sim_rig"]

CameraWrap = Callable[[Mapping[str, Camera]], Mapping[str, Camera]]


def sim_cameras(world: SimWorld) -> dict[str, SimCamera]:
    """Every camera of the world behind the camera interface."""
    return {name: SimCamera(world, name) for name in world.cameras}


def sim_rig(world: SimWorld, wrap_cameras: CameraWrap | None = None) -> Rig:
    """The world as a rig; `wrap_cameras` (a recorder's, a console's tap) sees every read, the
    depth camera's included."""
    cameras: Mapping[str, Camera] = sim_cameras(world)
    if wrap_cameras is not None:
        cameras = wrap_cameras(cameras)
    depth = StereoDepthCamera(cameras["stereo_left"], cameras["stereo_right"])
    return Rig(
        sim_arms(world),
        cameras,
        world.believed_bench,
        world.kinematics,
        depth,
        InProcessSimControl(world),
        clock=SimClock(world),
    )
