"""Render the bench's cameras to files: one camera to an image (camera placement checks, README
picture), or the stereo pair as a snapshot folder `houston estimate --dir` reads (the gripper's
encoder position beside it, and the needle's truth for scoring)."""

from __future__ import annotations

from pathlib import Path

import cv2

from houston.core.bench import ARM_NAMES
from houston.core.errors import HoustonError
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T
from houston.perception.pair_folder import SNAPSHOT_FOLDER, GripperFile, NeedleTruth, write_pair_folder
from houston.server.datasets.open_loop_handover import OpenLoopHandoverConfig
from houston.server.datasets.open_loop_handover import present as present_needle
from houston.sim.arm import sim_arm
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.rig import sim_rig
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld

__all__ = [
    "STEREO_LEFT",
    "STEREO_RIGHT",
    "render_snapshot",
    "render_stereo_snapshot",
    "render_stereo_snapshots",
]

STEREO_LEFT = "stereo_left"
STEREO_RIGHT = "stereo_right"


def _stage(world: SimWorld, config_id: int, giver: str, needle_id: int, present: bool, seed: int) -> None:
    """Reset to a configuration (cable error drawn from `seed`) and optionally present the needle."""
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)
    if present:
        T_jaw_n = T_jaw_needle(StartConfiguration.from_id(config_id), world.needle, LND_JAW.grip_depth_m)
        present_needle(sim_rig(world), giver, T_jaw_n, OpenLoopHandoverConfig())


def render_snapshot(
    world: SimWorld,
    out: Path,
    camera: str,
    config_id: int = 0,
    giver: str = "PSM1",
    needle_id: int = 1,
    present: bool = True,
    seed: int = 0,
) -> None:
    """Reset to a configuration, optionally present the needle, and write `camera`'s view."""
    if camera not in world.cameras:
        raise HoustonError(f"unknown camera {camera!r}; expected one of {sorted(world.cameras)}")
    _stage(world, config_id, giver, needle_id, present, seed)
    rgb = world.render(camera).rgb
    if not cv2.imwrite(str(out), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise HoustonError(f"cannot write image {out}")


def render_stereo_snapshot(
    world: SimWorld,
    out: Path,
    config_id: int = 0,
    giver: str = "PSM1",
    needle_id: int = 1,
    present: bool = True,
    seed: int = 0,
) -> tuple[Path, ...]:
    """Reset, optionally present, and write the rectified stereo pair at the cameras' full
    resolution into the folder `out` (perception.pair_folder's files); the paths written.

    gripper.json holds what the controller would know: the giver's control point as its
    encoders report it (`measured_cp`), through the calibrated camera pose, and the needle's
    nominal radius; and, marked as such, the true needle in the true left optical frame (the
    frame the images are rendered in)."""
    _stage(world, config_id, giver, needle_id, present, seed)
    left, right = world.cameras[STEREO_LEFT], world.cameras[STEREO_RIGHT]
    drawn_left, drawn_right = world.render(STEREO_LEFT), world.render(STEREO_RIGHT)
    T_calibrated_left_world = inv_T(SimCamera(world, STEREO_LEFT).T_world_camera)
    gripper_m = (T_calibrated_left_world @ sim_arm(world, giver).measured_cp())[:3, 3]
    radius_m = world.needle.radius_m
    truth = NeedleTruth.from_pose(inv_T(left.T_world_camera) @ world.T_world_needle(), radius_m)
    gripper = GripperFile(gripper_m, radius_m, giver, left.info.frame_id, truth)
    masks = (drawn_left.needle_mask, drawn_right.needle_mask)
    return write_pair_folder(out, drawn_left.rgb, drawn_right.rgb, left.info, right.info, gripper, masks)


def render_stereo_snapshots(
    world: SimWorld, out: Path, count: int, needle_id: int = 1, present: bool = True, seed: int = 0
) -> list[Path]:
    """`count` stereo snapshots into `out`/pair_0000, ... as a lab takes them of its bench: the
    arms giving in turn, each in the 28 configurations in turn, cable error drawn from `seed` + k;
    snapshots already there are kept (a killed run resumes). The folders, in order."""
    from houston.perception.pair_folder import PAIR_FILES
    from houston.sim.configurations import N_CONFIGURATIONS

    folders = []
    for k in range(count):
        folder = Path(out) / SNAPSHOT_FOLDER.format(k)
        if not all((folder / name).is_file() for name in PAIR_FILES):
            config, giver = (k // len(ARM_NAMES)) % N_CONFIGURATIONS, ARM_NAMES[k % len(ARM_NAMES)]
            render_stereo_snapshot(world, folder, config, giver, needle_id, present, seed + k)
        folders.append(folder)
    return folders
