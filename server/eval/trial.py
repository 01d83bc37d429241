"""`houston handover`: one headless trial (or N in a row) in the simulator, scored after the fact.

The controller sees only the arm and camera interfaces; the scorer reads ground truth: who
holds the needle, the true wire where the controller planned the grasp (the approach event's
`p_world_grasp`) and where the receiver's jaws really are when they close. `failure_mode.classify`
names the mode from those: P (presentation: the needle lost, or the wire out of the correction's
reach of the planned grasp point), X or Y (the correction still needed at the close lies mostly
along that world axis, across the wire).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from houston.control.grasp_policy import GraspPolicyConfig
from houston.control.handover_events import HandoverEvent, HandoverResult
from houston.control.methods import SHIPPED, WeightSet, build_controller, method
from houston.core.bench import other_arm
from houston.core.interfaces import Arm
from houston.core.tool import LND_JAW
from houston.server.eval.failure_cause import PolicyStep, TrialEvidence, cause_of
from houston.server.eval.failure_mode import FailureClassification, classify, correction_needed_xy_m
from houston.server.eval.in_hand import in_hand_from_truth
from houston.server.recordings.writer import TrialRecorder
from houston.sim.rig import sim_rig
from houston.sim.scorer import handover_verdict
from houston.sim.world import SimWorld

__all__ = ["TrialOutcome", "jaw_point_true", "run_trial"]


@dataclass(frozen=True)
class TrialOutcome:
    """A trial as the scorer sees it. `correction_x_mm` / `correction_y_mm`: the correction
    still needed (world x, y; across the wire) when the receiver last closed, None if it did not
    close in the last handover tried; `planned_miss_mm`: how far (per axis, horizontally) the
    true wire was from that handover's planned grasp point, None if no grasp was planned; for a
    failed trial, the evidence of its failed handover (`failure_cause.TrialEvidence.to_json`)
    and the cause it points to; `in_hand`: after each handover done, how the receiver holds the
    needle (`in_hand.InHandPose.to_json`), what the next handover starts from; `handover_log`:
    for each handover tried, succeeded or not, its giver, the receiving arm's own error (its
    true jaws less where the controller's arm says they are: a compensated method's corrected
    one) and the correction needed when its approach ended (mm; ground truth), and the policy steps taken
    (`_GraspTruth.log_entry`), so a chain's handovers can be set beside single ones."""

    config_id: int
    giver: str
    method: str
    handovers: int
    success: bool
    failure_mode: str | None
    failure_phase: str | None
    perceived_success: bool
    sim_s_per_handover: float
    phase_s: dict[str, float] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    correction_x_mm: float | None = None
    correction_y_mm: float | None = None
    planned_miss_mm: float | None = None
    evidence: dict | None = None
    cause: str | None = None
    in_hand: list[dict] = field(default_factory=list)
    handover_log: list[dict] = field(default_factory=list)

    def to_json(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "events"}


def jaw_point_true(world: SimWorld, arm: str) -> np.ndarray:
    """Ground truth: the middle of an arm's jaws (world, m, (3,))."""
    return LND_JAW.grip_point(world.T_world_tool_true(arm))


@dataclass
class _GraspTruth:
    """Ground truth about one handover's grasp, gathered from its events."""

    giver: str
    planned_world: np.ndarray | None = None
    lost_at_plan: bool = False
    jaws_world: np.ndarray | None = None
    wire_world: np.ndarray | None = None
    needed_at_approach: tuple[float, float] | None = None
    needed_before_descent: tuple[float, float] | None = None
    arm_error: tuple[float, float, float] | None = None
    steps: list[PolicyStep] = field(default_factory=list)
    checks: list[str] = field(default_factory=list)

    def needed_now(self, world: SimWorld, arm: str) -> tuple[float, float]:
        """The correction the receiver's true jaws need now (world x, y, m)."""
        needed = correction_needed_xy_m(jaw_point_true(world, arm), world.needle_points_world())
        return float(needed[0]), float(needed[1])

    def evidence(
        self, result: HandoverResult, classified: FailureClassification, max_correction_m: float
    ) -> TrialEvidence:
        return TrialEvidence(
            result.phase,
            result.reason,
            self.planned_world is not None,
            self.lost_at_plan,
            classified.planned_miss_m,
            self.needed_at_approach,
            classified.correction_needed_xy_m,
            tuple(self.steps),
            tuple(self.checks),
            max_correction_m,
            self.arm_error,
            self.needed_before_descent,
        )

    def log_entry(self, success: bool) -> dict:
        """This handover for the trial's `handover_log` (mm, rounded to 0.01)."""
        return {
            "giver": self.giver,
            "success": success,
            "arm_error_mm": None if self.arm_error is None else [_mm(v) for v in self.arm_error],
            "needed_at_approach_mm": None
            if self.needed_at_approach is None
            else [_mm(v) for v in self.needed_at_approach],
            "steps": len(self.steps),
        }

    def classify(self, world: SimWorld, max_correction_m: float) -> FailureClassification:
        lost = self.lost_at_plan if self.planned_world is not None else not world.holders
        wire = world.needle_points_world() if self.wire_world is None else self.wire_world
        return classify(lost, self.planned_world, self.jaws_world, wire, max_correction_m)


def _mm(value: float | None) -> float | None:
    return None if value is None else round(1e3 * value, 2)


def run_trial(
    world: SimWorld,
    config_id: int,
    giver: str,
    method_name: str,
    needle_id: int = 1,
    seed: int = 0,
    repeat: int = 1,
    recorder: TrialRecorder | None = None,
    weights: WeightSet = SHIPPED,
) -> TrialOutcome:
    """Reset and run up to `repeat` handovers with a named method, its networks `weights`'."""
    method(method_name)
    world.reset(config_id, needle_id=needle_id, seed=seed, giver=giver)
    wrap = None if recorder is None else recorder.wrap_cameras
    rig = sim_rig(world, wrap)
    assert rig.sim is not None  # an in-process world always offers its services
    max_correction_m = GraspPolicyConfig().max_correction_m
    truth = _GraspTruth(giver)
    controller_arms: dict[str, Arm] = dict(rig.arms)  # the controller's own, once it is built
    log: list[str] = []
    phase_s: dict[str, float] = {}
    last_phase, last_t = "start", 0.0

    def on_event(e: HandoverEvent) -> None:
        nonlocal last_phase, last_t
        log.append(f"{world.time_s:7.2f} s {e.arm} {e.phase} {e.text}".rstrip())
        phase_s[last_phase] = round(phase_s.get(last_phase, 0.0) + world.time_s - last_t, 3)
        last_phase, last_t = e.phase, world.time_s
        if e.p_world_grasp is not None:  # the approach: the grasp is planned
            truth.planned_world = np.asarray(e.p_world_grasp, float)
            truth.lost_at_plan = truth.giver not in world.holders
            truth.wire_world = world.needle_points_world()
        first_look = e.phase == "close" and truth.needed_at_approach is None  # no step, no descent event
        needed = truth.needed_now(world, e.arm) if e.phase in ("correct", "descend") or first_look else None
        if needed is not None and truth.needed_at_approach is None:
            truth.needed_at_approach = needed  # before any policy step
            # Where the controller believes the jaws are: its own arms (a compensated method's
            # corrected ones), not the encoders'.
            believed = LND_JAW.grip_point(controller_arms[e.arm].measured_cp())
            ex, ey, ez = (float(v) for v in jaw_point_true(world, e.arm) - believed)
            truth.arm_error = (ex, ey, ez)
        if e.phase == "correct" and needed is not None:
            truth.steps.append(PolicyStep(e.text, float(e.update_size), needed[0 if e.text == "x" else 1]))
        if e.phase == "descend":
            truth.needed_before_descent = needed
        if e.phase == "verify":
            truth.checks.append(e.text)
        if e.phase == "close":
            truth.jaws_world = jaw_point_true(world, e.arm)
            truth.wire_world = world.needle_points_world()
        if recorder is not None:
            recorder.event(e)

    controller = build_controller(
        rig,
        method_name,
        world.needle.radius_m,
        on_event=on_event,
        wrap_observer=None if recorder is None else recorder.wrap_observer,
        weights=weights,
    )
    controller_arms.update(controller.arms)
    if recorder is not None:
        recorder.attach(world, controller.arms)
    done, current, mode, phase, perceived = 0, giver, None, None, True
    evidence: TrialEvidence | None = None
    in_hand: list[dict] = []
    handover_log: list[dict] = []
    for _ in range(repeat):
        truth = _GraspTruth(current)
        receiver = other_arm(current)
        result = controller.handover(current)
        after = rig.sim.ground_truth()
        truly = handover_verdict(after, receiver).success
        handover_log.append(truth.log_entry(truly))
        if not truly:
            phase = result.phase
            classified = truth.classify(world, max_correction_m)
            mode = classified.mode
            evidence = truth.evidence(result, classified, max_correction_m)
            perceived = result.success
            break
        done += 1
        held = in_hand_from_truth(after.T_world_tool[receiver], after.T_world_needle, world.needle)
        in_hand.append(held.to_json())
        perceived = result.success
        if not result.success:
            break
        current = receiver
    last = truth.classify(world, max_correction_m)
    needed = last.correction_needed_xy_m or (None, None)
    return TrialOutcome(
        config_id,
        giver,
        method_name,
        done,
        done == repeat,
        mode,
        phase,
        perceived,
        world.time_s / max(done, 1),
        phase_s,
        log,
        _mm(needed[0]),
        _mm(needed[1]),
        _mm(last.planned_miss_m),
        None if evidence is None else evidence.to_json(),
        None if evidence is None else cause_of(evidence),
        in_hand,
        handover_log,
    )
