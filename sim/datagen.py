"""The renderer side of `houston datagen`: domain-randomised stereo renders of needles with
ground-truth masks.

Two sets, as in the paper: *floating* needles (random radius, wire, appearance and pose, displaced
stereo camera, random lighting, table texture and distractors) and *in_gripper* needles on the
actual bench (the paper's hand-labelled real images; here labelled by the renderer); and a third,
*empty*: the same bench scenes with no needle, the window on the jaws, so the network learns
that jaws, shafts and seams near the gripper are not a needle. Each
sample is a window of the full-resolution camera around the needle — the wire keeps its real
width in pixels — with the window's own calibration, so it is a rectified pair in its own
right. Every sample is drawn from (seed, set, id) alone, so an interrupted run resumes exactly.
"""

from __future__ import annotations

import numpy as np

from houston.core.bench import ARM_NAMES
from houston.core.interfaces import Roi
from houston.core.segmentation_data import (
    APPEARANCE_FIELD,
    BENCH_APPEARANCE,
    EMPTY_SET,
    FLOATING_SET,
    IN_GRIPPER_SET,
    RANDOMISED_APPEARANCE,
)
from houston.core.transforms import inv_T, look_at_R, make_T, quat_xyzw_to_R
from houston.core.windows import stereo_windows
from houston.sim.datagen_config import DatagenConfig
from houston.sim.needle import NeedleAppearance, NeedleSpec
from houston.sim.pinhole import CameraModel
from houston.sim.pybullet_appearance import PybulletAppearance, float3, random_pybullet_appearance
from houston.sim.world import SimWorld

__all__ = [
    "HIDDEN_NEEDLE_POSE",
    "NEEDLE_TINT",
    "SAMPLERS",
    "DatagenConfig",
    "empty_sample",
    "floating_sample",
    "in_gripper_sample",
]

HIDDEN_NEEDLE_POSE = make_T(p=np.array([0.0, 0.0, -1.0]))
"""T_world_needle of a scene without a needle: 1 m below the table, in no camera's view."""
# Steel under coloured light: each channel of a floating needle's grey off by up to this share.
NEEDLE_TINT = 0.12


def _windows(
    left: CameraModel, right: CameraModel, point_world: np.ndarray, cfg: DatagenConfig, offset_px: np.ndarray
) -> tuple[Roi, Roi]:
    point_left = (inv_T(left.T_world_camera) @ np.append(point_world, 1.0))[:3]
    return stereo_windows(left.info, right.info, point_left, cfg.window_width, cfg.window_height, offset_px)


def _random_needle(rng: np.random.Generator) -> NeedleSpec:
    grey = rng.uniform(0.3, 0.85)
    r, g, b = np.clip(grey * (1.0 + rng.uniform(-NEEDLE_TINT, NEEDLE_TINT, 3)), 0.0, 1.0)
    appearance = NeedleAppearance(
        rgba=(float(r), float(g), float(b), 1.0), specular=float(rng.uniform(0.3, 1.0))
    )
    return NeedleSpec(
        radius_m=float(rng.uniform(0.006, 0.02)),
        wire_diameter_m=float(rng.uniform(0.0006, 0.001)),
        arc_fraction=float(rng.uniform(0.3, 0.5)),
        appearance=appearance,
    )


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return quat_xyzw_to_R(q / np.linalg.norm(q))


def _displaced_stereo(world: SimWorld, rng: np.random.Generator) -> tuple[CameraModel, CameraModel]:
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    eye = left.T_world_camera[:3, 3] + rng.uniform(-0.03, 0.03, 3)
    target = np.array(world.bench.world.workspace_center_m) + rng.uniform(-0.02, 0.02, 3)
    T_left = make_T(look_at_R(eye, target, np.array([0.0, 0.0, 1.0])), eye)
    T_left_right = inv_T(left.T_world_camera) @ right.T_world_camera
    fields = {k: getattr(left, k) for k in ("width", "height", "fx", "fy", "cx", "cy", "near_m", "far_m")}
    return (
        CameraModel(left.name, T_world_camera=T_left, **fields),
        CameraModel(right.name, T_world_camera=T_left @ T_left_right, tx_m=right.tx_m, **fields),
    )


def _entry(kind: str, left: CameraModel, right: CameraModel, rois: tuple[Roi, Roi], world: SimWorld) -> dict:
    T_left_needle = inv_T(left.T_world_camera) @ world.T_world_needle()
    needle = world.needle
    return {
        "kind": kind,
        "left_info": left.info.window(rois[0]).to_json(),
        "right_info": right.info.window(rois[1]).to_json(),
        "T_left_needle": T_left_needle.tolist(),
        "radius_m": needle.radius_m,
        "wire_diameter_m": needle.wire_diameter_m,
        "arc_rad": needle.arc_rad,
    }


def floating_sample(world: SimWorld, rng: np.random.Generator, cfg: DatagenConfig) -> tuple:
    """One floating-needle sample: (left rgb, right rgb, left mask, right mask, entry)."""
    world.reset(int(rng.integers(28)), seed=int(rng.integers(1 << 30)), style=random_pybullet_appearance(rng))
    for name in ARM_NAMES:  # arms in random poses: sometimes in view, as clutter
        home = world.arms[name].home
        world.teleport_arm(name, home + rng.uniform(-1, 1, 6) * np.array([0.5, 0.4, 0.05, 2.0, 1.0, 1.0]))
    world.set_needle(_random_needle(rng))
    centre = np.array(world.bench.world.workspace_center_m) + rng.uniform(
        [-0.04, -0.04, -0.025], [0.04, 0.04, 0.04]
    )
    world.place_needle(make_T(_random_rotation(rng), centre))
    left, right = _displaced_stereo(world, rng)
    centroid = world.needle_points_world().mean(axis=0)
    jitter = rng.uniform(-0.25, 0.25, 2) * np.array([cfg.window_width, cfg.window_height])
    rois = _windows(left, right, centroid, cfg, jitter)
    a, b = world.render_model(left, rois[0]), world.render_model(right, rois[1])
    return a.rgb, b.rgb, a.needle_mask, b.needle_mask, _entry(FLOATING_SET, left, right, rois, world)


def _bench_scene(
    world: SimWorld, rng: np.random.Generator, cfg: DatagenConfig
) -> tuple[str, bool, np.ndarray]:
    """The needle in a gripper at a random start configuration and pose, in the bench's look or
    a randomised one; returns (the holding arm, whether randomised, its tool's true position
    (3,) in the world, m)."""
    giver = ARM_NAMES[int(rng.integers(2))]
    randomised = bool(rng.random() < cfg.in_gripper_randomised)
    light = (
        random_pybullet_appearance(rng)
        if randomised
        else PybulletAppearance(light_direction=float3(rng.normal(size=3) * 0.5 + [0, 0, 1]))
    )
    needle_id = int(rng.choice([1, 2, 3, 4], p=[0.7, 0.1, 0.1, 0.1]))
    world.reset(
        int(rng.integers(28)), needle_id=needle_id, seed=int(rng.integers(1 << 30)), giver=giver, style=light
    )
    home = world.arms[giver].home
    world.teleport_arm(giver, home + rng.uniform(-1, 1, 6) * np.array([0.25, 0.2, 0.015, np.pi, 0.9, 0.9]))
    return giver, randomised, world.T_world_tool_true(giver)[:3, 3]


def _bench_sample(
    world: SimWorld,
    rng: np.random.Generator,
    cfg: DatagenConfig,
    kind: str,
    giver: str,
    randomised: bool,
    tool: np.ndarray,
    focus: np.ndarray,
) -> tuple:
    left, right = world.cameras["stereo_left"], world.cameras["stereo_right"]
    jitter = rng.uniform(-0.15, 0.15, 2) * np.array([cfg.window_width, cfg.window_height])
    rois = _windows(left, right, focus, cfg, jitter)
    a, b = world.render_model(left, rois[0]), world.render_model(right, rois[1])
    entry = _entry(kind, left, right, rois, world)
    entry["gripper_left"] = (inv_T(left.T_world_camera) @ np.append(tool, 1.0))[:3].tolist()
    entry["giver"] = giver
    entry[APPEARANCE_FIELD] = RANDOMISED_APPEARANCE if randomised else BENCH_APPEARANCE
    return a.rgb, b.rgb, a.needle_mask, b.needle_mask, entry


def in_gripper_sample(world: SimWorld, rng: np.random.Generator, cfg: DatagenConfig) -> tuple:
    """One bench sample: the needle in a gripper at a random start configuration and pose."""
    giver, randomised, tool = _bench_scene(world, rng, cfg)
    focus = 0.5 * (tool + world.needle_points_world().mean(axis=0))
    return _bench_sample(world, rng, cfg, IN_GRIPPER_SET, giver, randomised, tool, focus)


def empty_sample(world: SimWorld, rng: np.random.Generator, cfg: DatagenConfig) -> tuple:
    """One bench sample without a needle (the negatives the estimator's window meets when a
    grasp missed or the needle fell): the in-gripper scene, the needle taken out of every
    camera's view, the window around the jaws; both masks empty."""
    giver, randomised, tool = _bench_scene(world, rng, cfg)
    world.place_needle(HIDDEN_NEEDLE_POSE)
    return _bench_sample(world, rng, cfg, EMPTY_SET, giver, randomised, tool, tool)


SAMPLERS = {FLOATING_SET: floating_sample, IN_GRIPPER_SET: in_gripper_sample, EMPTY_SET: empty_sample}
