"""`houston collect`: grasp demonstrations in the simulator by automatic offsets.

As in the paper, each demonstration first runs the controller's own pre-handover routine
(acquisition, presentation and handover positioning, from perception), so the crops look like
those the policy will see; then the receiver is placed above the wire at the correct grasp
position found from ground truth (allowed here: it generates demonstrations, it is not the
controller) and visits random x/y offsets (see `OffsetConfig`), both crops of each placement
labelled by the direction along their axis that brings the jaws back over the wire (only the
offset across the wire counts: along it the grasp is as good and the crop shows no difference). Resumable:
demonstrations already stored are skipped.

With `after_handovers` K > 0 a demonstration starts where a chain's (K+1)th handover starts: the
shipped HOUSTON controller first hands the needle over K times (from the receiver when K is odd,
so that the giver holds it at the end), and the giver then holds it wherever those grasps left
it (issue 40: the chains' handovers meet needles, and so arm configurations, that the start
configurations never show). A demonstration whose handovers fail is skipped.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from houston.control.demos import (
    COLLECT_MANIFEST,
    MAX_AFTER_HANDOVERS,
    DemoDataset,
    OffsetConfig,
    auto_offsets,
)
from houston.control.handover_config import GRASP_ANGLE_RAD
from houston.control.methods import SHIPPED, WeightSet, build_controller
from houston.core.bench import ARM_NAMES, other_arm
from houston.core.errors import ConfigError
from houston.core.interfaces import Arm
from houston.core.rig import Rig
from houston.core.tool import LND_JAW
from houston.core.transforms import make_T, rot_z
from houston.server.datasets.open_loop_handover import receiver_grasp_pose
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

__all__ = ["collect_demonstrations", "far_end_frame", "handed_over", "place_truly", "pre_handover"]


def place_truly(world: SimWorld, arm: Arm, T_target: np.ndarray, iterations: int = 4) -> None:
    """Command the arm until its *true* tool position is at the target (ground truth loop)."""
    T_cmd = T_target.copy()
    for _ in range(iterations):
        arm.move_cp(T_cmd)
        arm.wait()
        error = T_target[:3, 3] - world.T_world_tool_true(arm.name)[:3, 3]
        if np.linalg.norm(error) < 5e-5:
            break
        T_cmd = make_T(p=error) @ T_cmd


def far_end_frame(world: SimWorld, giver: str) -> np.ndarray:
    """The true needle frame re-anchored as the controller anchors its estimate: x toward the
    end of the arc farther from the giver's jaws (the paper's c_t), the arc running from there,
    so demonstrations grasp where the controller will."""
    T = world.T_world_needle()
    span = 2 * np.pi * world.needle.arc_fraction
    r = world.needle.radius_m
    tip = T[:3, :3] @ np.array([r, 0.0, 0.0]) + T[:3, 3]
    tail = T[:3, :3] @ np.array([r * np.cos(span), r * np.sin(span), 0.0]) + T[:3, 3]
    T_jaw = world.T_world_tool_true(giver)
    jaw = LND_JAW.grip_point(T_jaw)
    if np.linalg.norm(tip - jaw) >= np.linalg.norm(tail - jaw):
        return T
    return T @ make_T(rot_z(span)) @ make_T(np.diag([1.0, -1.0, -1.0]))


def pre_handover(world: SimWorld, rig: Rig, giver_name: str, weights: WeightSet = SHIPPED) -> bool:
    """The controller's own acquisition, presentation and positioning (the Open Loop method's,
    whose correction is never reached; its segmentation `weights`'); whether the needle was seen
    and is still held."""
    controller = build_controller(rig, "open_loop", world.needle.radius_m, weights=weights)
    result = controller.prepare(giver_name)
    return result.phase != "acquire" and bool(world.holders)


def handed_over(
    world: SimWorld, rig: Rig, first_giver: str, times: int, weights: WeightSet = SHIPPED
) -> bool:
    """Hand the needle over `times` times with the HOUSTON controller from `first_giver`, scored
    from ground truth; whether every one of them succeeded."""
    controller = build_controller(rig, "houston", world.needle.radius_m, weights=weights)
    giver = first_giver
    for _ in range(times):
        receiver = other_arm(giver)
        if not controller.handover(giver).success or tuple(world.holders) != (receiver,):
            return False
        giver = receiver
    return True


def collect_demonstrations(
    world: SimWorld,
    out: Path,
    demos_per_arm: int = 100,
    seed: int = 0,
    grasp_angle_rad: float = GRASP_ANGLE_RAD,
    progress: bool = True,
    offsets: OffsetConfig | None = None,
    receivers: tuple[str, ...] = ARM_NAMES,
    weights: WeightSet = SHIPPED,
    after_handovers: int = 0,
) -> dict[str, int]:
    """Collect auto-offset demonstrations with `receivers` (both arms by default) receiving, the
    presentation seeing through `weights`' segmentation (a lab's fine-tuned one on its bench),
    each after `after_handovers` handovers (0: from a start configuration); returns samples per
    arm."""
    if not 0 <= after_handovers <= MAX_AFTER_HANDOVERS:
        raise ConfigError(f"--after-handovers must be within 0..{MAX_AFTER_HANDOVERS}, got {after_handovers}")
    dataset = DemoDataset(out)
    chained = f" --after-handovers {after_handovers}" if after_handovers else ""
    made_by = {
        "command": f"houston collect --out {out} --demos {demos_per_arm} --seed {seed}"
        f" --arms {' '.join(receivers)}{chained}",
        "weights": weights.to_json(),
        "grasp_angle_rad": grasp_angle_rad,
        "offsets": asdict(offsets or OffsetConfig()),
    }
    (Path(out) / COLLECT_MANIFEST).write_text(json.dumps(made_by, indent=2) + "\n")
    rig = sim_rig(world)
    done = {(e["arm"], e["demo"]) for e in dataset.entries() if "demo" in e}
    for a, receiver_name in enumerate(ARM_NAMES):
        if receiver_name not in receivers:
            continue
        giver_name = other_arm(receiver_name)
        todo = [k for k in range(demos_per_arm) if (receiver_name, k) not in done]
        for k in tqdm(todo, desc=f"collect {receiver_name}", disable=not progress or not todo, unit="demo"):
            rng = np.random.default_rng([seed, a, k])
            config_id = int(rng.integers(28))
            first = giver_name if after_handovers % 2 == 0 else receiver_name
            world.reset(config_id, seed=int(rng.integers(1 << 30)), giver=first)
            receiver = rig.arms[receiver_name]
            if not handed_over(world, rig, first, after_handovers, weights):
                continue
            if not pre_handover(world, rig, giver_name, weights):
                continue
            receiver.jaw_move(LND_JAW.open_rad)
            T_grasp = receiver_grasp_pose(far_end_frame(world, giver_name), world.needle, grasp_angle_rad)
            tangent = T_grasp[:3, 0]  # the jaw axis lies along the wire
            T_pre = T_grasp @ make_T(p=np.array([0.0, 0.0, -0.01]))
            place_truly(world, receiver, T_pre)
            correct = LND_JAW.grip_point(T_pre)

            def arm_error(receiver: Arm = receiver) -> np.ndarray:
                true_jaws = LND_JAW.grip_point(world.T_world_tool_true(receiver.name))
                return true_jaws - LND_JAW.grip_point(receiver.measured_cp())

            def true_offset(receiver: Arm = receiver, correct: np.ndarray = correct) -> np.ndarray:
                return LND_JAW.grip_point(world.T_world_tool_true(receiver.name)) - correct

            auto_offsets(
                dataset,
                receiver,
                rig.cameras,
                true_offset,
                rng,
                offsets,
                wire_tangent=tangent,
                arm_error=arm_error,
                demo=k,
                config_id=config_id,
                **({"after_handovers": after_handovers} if after_handovers else {}),
            )
    counts: dict[str, int] = {}
    for e in dataset.entries():
        counts[e["arm"]] = counts.get(e["arm"], 0) + 1
    return counts
