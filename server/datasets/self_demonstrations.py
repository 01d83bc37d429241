"""`houston collect --self-supervised`: grasp demonstrations the robot collects itself.

The paper's hypothesis, self-supervised demonstration collection, on any rig (the in-process
simulator, a simulator node over the bus, a robot). Each demonstration runs the controller's
own pre-handover routine (acquisition, presentation and handover positioning from perception,
`houston.server.datasets.demonstrations.pre_handover`'s, without its ground truth); then, with
the giver holding the needle throughout, the receiver finds where the wire really is with its own
jaws and encoders (`houston.control.wire_probe.find_wire`: close, read the jaw angle, open, ...)
from the open-loop grasp perception plans, and visits random offsets from above the wire it
found (`houston.control.demos.auto_offsets`), each crop labelled with the direction back over
that wire as the encoders see it. Every approach comes from one side in each joint
(`houston.control.takeup`), so the cables' play is the same at the probes and the placements;
the jaws' turn about the approach is drawn once per demonstration (the arm's error changes by
millimetres with the wrist's turn, and each turn would need its own probing). A demonstration
whose probing does not find the wire, or after which the giver's jaw no longer reads a held wire,
is skipped.

Nothing here reads the simulator's truth: the rig's simulator services are narrowed to the scene
reset (`ResetOnly`, a person's act on a real bench) before anything else sees the rig. What an
audit needs is recorded instead: each sample's demonstration, configuration and seed, and the
probing's account in `probing.jsonl` (every attempt, found or not, its closes and robot
seconds). A scorer that may read the truth (`houston.server.datasets.label_audit`) listens
through `CollectionListener` and writes its own file, which nothing here reads.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from tqdm import tqdm

from houston.control.demos import COLLECT_MANIFEST, DemoDataset, OffsetConfig, auto_offsets
from houston.control.grasp_approach import approach_candidates
from houston.control.grasp_geometry import arc_point, counter_clockwise_frame, top_down_grasp
from houston.control.handover import HandoverController
from houston.control.handover_config import GRASP_ANGLE_RAD, HandoverConfig
from houston.control.methods import SHIPPED, WeightSet, build_controller
from houston.control.needle_observer import needle_frame
from houston.control.needle_track import seen
from houston.control.takeup import TakeUpArm
from houston.control.wire_probe import WireFix, WireProbeConfig, find_wire
from houston.core.bench import ARM_NAMES, other_arm
from houston.core.calibration_target import CharucoTarget
from houston.core.clock import Clock, WallClock
from houston.core.errors import ConfigError, HoustonError
from houston.core.interfaces import Arm
from houston.core.records import JsonlManifest
from houston.core.rig import GroundTruth, Rig
from houston.core.tool import LND_JAW
from houston.core.transforms import make_T, rot_z

__all__ = [
    "PROBING_LOG",
    "CollectionListener",
    "ResetOnly",
    "SelfCollectConfig",
    "TruthRefused",
    "collect_self_demonstrations",
]

PROBING_LOG = "probing.jsonl"
"""One JSON object per demonstration attempted: its probing's account (the collector's own)."""


class TruthRefused(HoustonError):
    """The self-supervised collection asked for something only the simulator knows."""


class ResetOnly:
    """A rig's simulator services narrowed to what a person does on a real bench: reset the
    scene (the needle into the giver's jaws). Ground truth, stepping and the plate refuse."""

    def __init__(self, reset: Callable[..., None]) -> None:
        self._reset = reset

    def reset(self, config_id: int, needle_id: int = 1, seed: int = 0, giver: str = "PSM1") -> None:
        self._reset(config_id, needle_id=needle_id, seed=seed, giver=giver)

    def ground_truth(self) -> GroundTruth:
        raise TruthRefused("the self-supervised collection reads no ground truth")

    def settle(self, duration_s: float) -> None:
        raise TruthRefused("the self-supervised collection does not step the simulator")

    def hold_plate(self, arm: str, target: CharucoTarget) -> None:
        raise TruthRefused("the self-supervised collection uses no calibration plate")

    def release_plate(self) -> None:
        raise TruthRefused("the self-supervised collection uses no calibration plate")


class CollectionListener(Protocol):
    """Hears the collection as it goes (a scorer): the receiver placed over the wire its probing
    found, and each sample stored (its manifest entry), the arm still where the crop was taken."""

    def reference(self, arm: str, demo: int, fix: WireFix) -> None: ...

    def sample(self, entry: dict[str, Any]) -> None: ...


class _HeardDataset(DemoDataset):
    """The dataset, telling a listener of each sample it stores."""

    def __init__(self, root: Path, listener: CollectionListener | None) -> None:
        super().__init__(root)
        self._listener = listener

    def append(self, arm: str, axis: str, crop: np.ndarray, label: int, source: str, **meta: Any) -> int:
        sample_id = super().append(arm, axis, crop, label, source, **meta)
        if self._listener is not None:
            self._listener.sample(dict(meta, id=sample_id, arm=arm, axis=axis, label=int(label)))
        return sample_id


@dataclass(frozen=True)
class SelfCollectConfig:
    """The self-supervised collection's settings: the placements (`offsets`; their `yaw_deg`
    bounds the turn drawn once per demonstration), the probing, the approach height above the
    grasp (m), the grasp's angle along the arc (rad) and the robot seconds a motion may take."""

    offsets: OffsetConfig = field(default_factory=OffsetConfig)
    probe: WireProbeConfig = field(default_factory=WireProbeConfig)
    approach_m: float = HandoverConfig().approach_m
    grasp_angle_rad: float = GRASP_ANGLE_RAD
    timeout_s: float = 5.0

    def __post_init__(self) -> None:
        if not 0.002 <= self.approach_m <= 0.03:
            raise ConfigError(f"self-collect approach_m: must be within 0.002..0.03 m, got {self.approach_m}")


def _plan(controller: HandoverController, giver: Arm, radius_m: float, angle_rad: float) -> np.ndarray | None:
    """The controller's open-loop grasp of the needle in `giver`'s jaws (T_world_tool (4, 4),
    jaw x along the perceived wire), from a fresh view or the one carried by the giver's
    encoders; None if perception has neither."""
    state = controller.observer.observe(giver)
    if not seen(state):
        carried = controller.observer.carried(giver)
        if carried is None:
            return None
        state = carried
    point, tangent = arc_point(counter_clockwise_frame(state, needle_frame(state)), radius_m, angle_rad)
    return top_down_grasp(point, tangent, LND_JAW.grip_depth_m)


def _approach(
    arm: TakeUpArm, T_grasp: np.ndarray, yaw_rad: float, cfg: SelfCollectConfig
) -> np.ndarray | None:
    """Send the receiver above the grasp turned by `yaw_rad`, trying the controller's approach
    candidates (either jaw first, turned, tilted) until the arm takes one; that jaw pose."""
    hc = HandoverConfig()
    lift = make_T(p=np.array([0.0, 0.0, -cfg.approach_m]))
    for T_jaws in approach_candidates(
        T_grasp @ make_T(rot_z(yaw_rad)),
        hc.approach_yaw_step_rad,
        hc.approach_yaw_steps,
        hc.approach_tilt_step_rad,
        hc.approach_tilt_steps,
    ):
        if arm.move_cp(T_jaws @ lift).accepted:
            arm.wait(cfg.timeout_s)
            return T_jaws
    return None


def _holds(arm: Arm, cfg: SelfCollectConfig) -> bool:
    """Whether `arm`'s jaw reads a held wire (stopped short of closed)."""
    return arm.jaw_measured() >= cfg.probe.stopped_rad


def collect_self_demonstrations(
    rig: Rig,
    out: Path,
    needle_radius_m: float,
    demos_per_arm: int = 100,
    seed: int = 0,
    progress: bool = True,
    config: SelfCollectConfig | None = None,
    receivers: tuple[str, ...] = ARM_NAMES,
    weights: WeightSet = SHIPPED,
    listener: CollectionListener | None = None,
    command: str = "",
) -> dict[str, int]:
    """Collect self-supervised demonstrations on `rig` into `out` with `receivers` receiving a
    needle of (known) radius `needle_radius_m`, presentation seeing through `weights`; resumable
    (demonstrations attempted before are skipped); `listener` hears references and samples;
    `command` is the command line `collect.json` records. Returns samples per arm."""
    if rig.sim is None:
        raise ConfigError(
            "self-supervised collection resets the scene through the rig; this rig has no reset"
        )
    cfg = config or SelfCollectConfig()
    services = ResetOnly(rig.sim.reset)
    rig = replace(rig, sim=services)
    clock: Clock = rig.clock or WallClock()
    out = Path(out)
    dataset = _HeardDataset(out, listener)
    log = JsonlManifest(out / PROBING_LOG)
    made_by = {
        "command": command
        or f"houston collect --self-supervised --out {out} --demos {demos_per_arm} --seed {seed}"
        f" --arms {' '.join(receivers)}",
        "supervision": "self",
        "weights": weights.to_json(),
        "grasp_angle_rad": cfg.grasp_angle_rad,
        "offsets": asdict(cfg.offsets),
        "probe": asdict(cfg.probe),
    }
    (out / COLLECT_MANIFEST).write_text(json.dumps(made_by, indent=2) + "\n")
    done = {(e["arm"], e["demo"]) for e in log.entries()}
    placements = replace(cfg.offsets, yaw_deg=0.0)
    for a, receiver_name in enumerate(ARM_NAMES):
        if receiver_name not in receivers:
            continue
        giver_name = other_arm(receiver_name)
        todo = [k for k in range(demos_per_arm) if (receiver_name, k) not in done]
        for k in tqdm(
            todo, desc=f"self-collect {receiver_name}", disable=not progress or not todo, unit="demo"
        ):
            rng = np.random.default_rng([seed, a, k])
            config_id = int(rng.integers(28))
            reset_seed = int(rng.integers(1 << 30))
            yaw_rad = float(np.deg2rad(rng.uniform(-cfg.offsets.yaw_deg, cfg.offsets.yaw_deg)))
            meta = {"demo": k, "config_id": config_id, "seed": reset_seed}
            services.reset(config_id, seed=reset_seed, giver=giver_name)  # a person's act
            start = clock.now_s()
            entry = _one(
                rig,
                dataset,
                clock,
                cfg,
                placements,
                giver_name,
                receiver_name,
                needle_radius_m,
                weights,
                yaw_rad,
                rng,
                listener,
                meta,
            )
            log.append(
                dict(
                    meta,
                    arm=receiver_name,
                    yaw_deg=round(float(np.rad2deg(yaw_rad)), 2),
                    demo_s=round(clock.now_s() - start, 3),
                    **entry,
                )
            )
    counts: dict[str, int] = {}
    for e in dataset.entries():
        counts[e["arm"]] = counts.get(e["arm"], 0) + 1
    return counts


def _one(
    rig: Rig,
    dataset: DemoDataset,
    clock: Clock,
    cfg: SelfCollectConfig,
    placements: OffsetConfig,
    giver_name: str,
    receiver_name: str,
    radius_m: float,
    weights: WeightSet,
    yaw_rad: float,
    rng: np.random.Generator,
    listener: CollectionListener | None,
    meta: dict[str, Any],
) -> dict[str, Any]:
    """One demonstration from the scene just reset; its account for the probing log (found,
    why not, closes, seconds, samples)."""
    controller = build_controller(rig, "open_loop", radius_m, weights=weights)
    giver, receiver = rig.arms[giver_name], rig.arms[receiver_name]
    if not controller.prepare(giver_name).success or not _holds(giver, cfg):
        return {"found": False, "reason": "presentation failed", "probes": 0, "probe_s": 0.0, "samples": 0}
    T_grasp = _plan(controller, giver, radius_m, cfg.grasp_angle_rad)
    if T_grasp is None:
        return {
            "found": False,
            "reason": "perception lost the needle",
            "probes": 0,
            "probe_s": 0.0,
            "samples": 0,
        }
    placing = TakeUpArm(receiver, rig.kinematics, cfg.probe.takeup)
    receiver.jaw_move(cfg.probe.opening_rad)
    T_jaws = _approach(placing, T_grasp, yaw_rad, cfg)
    if T_jaws is None:
        return {
            "found": False,
            "reason": "no approach the arm takes",
            "probes": 0,
            "probe_s": 0.0,
            "samples": 0,
        }
    fix = find_wire(receiver, rig.kinematics, T_jaws, T_grasp[:3, 0], clock, cfg.probe)
    account: dict[str, Any] = {
        "found": fix.found,
        "reason": fix.reason,
        "probes": fix.probes,
        "probe_s": round(fix.seconds, 3),
        "slope": round(fix.slope, 4),
        "sights": [{k: round(v * 1e3, 3) for k, v in asdict(s).items()} for s in fix.sights],
    }
    lift = make_T(p=np.array([0.0, 0.0, -cfg.approach_m]))
    if fix.found:
        placing.move_cp(fix.over_wire(T_jaws @ lift))
        placing.wait(cfg.timeout_s)
    if not fix.found or not _holds(giver, cfg):
        return dict(
            account, found=False, reason=fix.reason or "the giver's jaw no longer holds the wire", samples=0
        )
    if listener is not None:
        listener.reference(receiver_name, int(meta["demo"]), fix)
    samples = auto_offsets(
        dataset,
        placing,
        rig.cameras,
        lambda: fix.offset(receiver.measured_cp()),
        rng,
        placements,
        timeout_s=cfg.timeout_s,
        wire_tangent=T_grasp[:3, 0],
        supervision="self",
        probes=fix.probes,
        probe_s=round(fix.seconds, 3),
        yaw_deg=round(float(np.rad2deg(yaw_rad)), 2),
        **meta,
    )
    return dict(account, samples=samples)
