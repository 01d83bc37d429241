"""The handover loop: present -> position -> grasp -> giver opens -> check -> roles swap.

Everything the controller knows comes from the arm and camera interfaces; whether the receiver
holds the needle is decided from perception. The grasp correction is pluggable
(`houston.control.grasp_correction`): the identity is the paper's Open Loop baseline (geometry +
IK, no correction); the learned x/y policies plug in the same way. Its settings are in
`houston.control.handover_config`, its events and results in `houston.control.handover_events`,
the receiver's approach in `houston.control.grasp_approach`; the verified grasp's checks and
retries (`VerifyConfig`) run here, on the controller's own grasp steps.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from houston.control.grasp_approach import along_approach, send_approach
from houston.control.grasp_check import GraspCheck, check_grasp
from houston.control.grasp_correction import GraspCorrection, OpenLoop
from houston.control.grasp_geometry import (
    across_wire_horizontal,
    arc_point,
    counter_clockwise_frame,
    top_down_grasp,
)
from houston.control.handover_config import HandoverConfig, VerifyConfig
from houston.control.handover_events import HandoverEvent, HandoverResult
from houston.control.needle_observer import Observer, needle_frame
from houston.control.needle_track import TrackingObserver, seen
from houston.control.presentation import acquire, position_for_handover, present_to_camera
from houston.control.stop import StoppableArm, StopSignal
from houston.core.bench import other_arm
from houston.core.errors import ConfigError, Stopped
from houston.core.interfaces import Arm
from houston.core.needle_state import MIN_INLIERS, NeedleState
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW

__all__ = ["PHASES", "HandoverController"]

PHASES = ("acquire", "present", "position", "grasp")


class _PhaseFailed(Exception):
    def __init__(self, phase: str, reason: str) -> None:
        super().__init__(f"{phase}: {reason}")
        self.phase, self.reason = phase, reason


class HandoverController:
    """Runs handovers between two arms from stereo perception."""

    def __init__(
        self,
        arms: Mapping[str, Arm],
        home_jp: Mapping[str, np.ndarray],
        observer: Observer,
        kinematics: PsmKinematics,
        center_world: np.ndarray,
        camera_position_world: np.ndarray,
        correction: GraspCorrection | None = None,
        config: HandoverConfig | None = None,
        on_event: Callable[[HandoverEvent], None] | None = None,
        hold_observer: Observer | None = None,
        stop: StopSignal | None = None,
    ) -> None:
        self.stop = stop or StopSignal()
        self.arms: dict[str, Arm] = {name: StoppableArm(arm, self.stop) for name, arm in arms.items()}
        self.home_jp = home_jp
        self.config = config or HandoverConfig()
        self.observer = TrackingObserver(observer)
        self.hold_observer = hold_observer or observer
        self.kinematics = kinematics
        self.center_world = np.asarray(center_world, float)
        self.camera_position_world = np.asarray(camera_position_world, float)
        self.correction = correction or OpenLoop()
        self._on_event = on_event

    def _emit(self, phase: str, arm: str, **fields: object) -> None:
        if self._on_event is not None:
            self._on_event(HandoverEvent(phase, arm, **fields))  # type: ignore[arg-type]  # fields are HandoverEvent's

    def _hook(self, arm: str) -> Callable[[str, dict], None]:
        def hook(phase: str, data: dict) -> None:
            self._emit(
                phase,
                arm,
                iteration=int(data.get("iteration", 0)),
                update_size=float(data.get("update_size", float("nan"))),
                inliers=int(data.get("inliers", 0)),
                T_world_target=data.get("target"),
            )

        return hook

    def _wait(self, arm: Arm) -> None:
        arm.wait(self.config.presentation.motion_timeout_s)

    def request_stop(self) -> None:
        """Halt motion at once (from any thread); the running handover ends as `stopped`."""
        self.stop.request()

    def handover(self, giver_name: str) -> HandoverResult:
        """One handover from `giver_name` to the other arm (`stopped` if a stop is requested)."""
        return self._run_phases(giver_name, PHASES)

    def prepare(self, giver_name: str) -> HandoverResult:
        """Everything before the grasp: acquire, present and position the needle."""
        return self._run_phases(giver_name, PHASES[:-1])

    def phase(self, name: str, giver_name: str) -> HandoverResult:
        """One phase alone (acquire, present, position, grasp), as the console's buttons run
        them; `success` says whether it completed."""
        if name not in PHASES:
            raise ConfigError(f"unknown phase {name!r}; expected one of {', '.join(PHASES)}")
        return self._run_phases(giver_name, (name,))

    def _run_phases(self, giver_name: str, phases: tuple[str, ...]) -> HandoverResult:
        receiver_name = self.other(giver_name)
        steps = {
            "acquire": self._acquire,
            "present": self._present,
            "position": self._position,
            "grasp": self._grasp,
        }
        giver, receiver = self.arms[giver_name], self.arms[receiver_name]
        verify = self.config.verify
        reacquisitions = verify.reacquisitions if verify is not None and phases == PHASES else 0
        try:
            k = 0
            while k < len(phases):
                try:
                    steps[phases[k]](giver, receiver)
                except _PhaseFailed as exc:
                    if exc.phase not in PHASES[:-1] or reacquisitions == 0:
                        raise
                    reacquisitions -= 1
                    self._emit("reacquire", giver_name, text=f"{exc.phase}: {exc.reason}; acquiring it again")
                    k = 0
                    continue
                k += 1
        except _PhaseFailed as exc:
            self._emit("failed", giver_name, text=f"{exc.phase}: {exc.reason}")
            return HandoverResult(giver_name, receiver_name, False, exc.phase, exc.reason)
        except Stopped as exc:
            self._emit("stopped", giver_name, text=str(exc))
            return HandoverResult(giver_name, receiver_name, False, "stopped", str(exc))
        return HandoverResult(giver_name, receiver_name, True, "done" if phases == PHASES else phases[-1])

    def other(self, arm_name: str) -> str:
        """The name of the other arm."""
        return other_arm(arm_name)

    def _acquire(self, giver: Arm, receiver: Arm) -> None:
        cfg = self.config
        self.observer.forget()
        receiver.jaw_move(LND_JAW.open_rad)
        receiver.move_jp(self.home_jp[receiver.name])
        self._wait(receiver)
        state = acquire(
            giver, self.home_jp[giver.name], self.observer, cfg.presentation, self._hook(giver.name)
        )
        if not state.found or state.inliers < MIN_INLIERS:
            raise _PhaseFailed("acquire", state.reason or "too few inliers")

    def _present(self, giver: Arm, receiver: Arm) -> None:
        present_to_camera(
            giver, self.observer, self.camera_position_world, self.config.presentation, self._hook(giver.name)
        )

    def _position(self, giver: Arm, receiver: Arm) -> None:
        result = position_for_handover(
            giver,
            receiver,
            self.observer,
            self.kinematics,
            self.center_world,
            self.config.presentation,
            self.config.grasp_angle_rad,
            self._hook(giver.name),
            self.observer.carried,
        )
        if not result.steps and result.reason:
            raise _PhaseFailed("position", result.reason)

    def _plan_grasp(self, giver: Arm) -> tuple[np.ndarray, np.ndarray]:
        """The grasp point on the perceived wire and the wire's direction there (world, (3,)
        each), from a fresh view or the last one carried by the giver's encoders."""
        state = self.observer.observe(giver)
        if not seen(state):
            carried = self.observer.carried(giver)
            if carried is None:
                raise _PhaseFailed("position", state.reason or "needle lost after positioning")
            self._emit("grasp", giver.name, inliers=state.inliers, text=f"{state.reason}; {carried.reason}")
            state = carried
        T_needle = counter_clockwise_frame(state, needle_frame(state))
        return arc_point(T_needle, self.observer.radius_m, self.config.grasp_angle_rad)

    def _close_on(
        self,
        receiver: Arm,
        point: np.ndarray,
        tangent: np.ndarray,
        aim: np.ndarray | None = None,
        correct: bool = True,
    ) -> np.ndarray:
        """Approach above `aim` (world, m; None: the planned `point` on the perceived wire) with
        the jaws across the wire's `tangent`, correct (unless `correct` is False), descend, refine
        and close; where the encoders put the middle of the jaws as they closed (world, m, (3,))."""
        cfg = self.config
        T_grasp = top_down_grasp(point if aim is None else aim, tangent, LND_JAW.grip_depth_m)
        # The two jaws are alike: turned half a turn about the approach they grasp the same
        # wire, which the wrist may reach when it cannot reach the first; turned a little,
        # they still close across it.
        _, command = send_approach(
            receiver,
            T_grasp,
            cfg.approach_m,
            cfg,
            lambda T_pre: self._emit(
                "grasp", receiver.name, text="approach", T_world_target=T_pre, p_world_grasp=point
            ),
        )
        if not command.accepted:
            raise _PhaseFailed("grasp", f"receiver refused the approach: {command.reason}")
        self._wait(receiver)
        name = receiver.name
        self.correction.on_step = lambda axis, i, step: self._emit(
            "correct", name, iteration=i, update_size=step, text=axis
        )
        if correct:
            self.correction.correct(receiver)
        self._emit("descend", receiver.name)
        command = along_approach(receiver, cfg.approach_m)
        if not command.accepted:
            raise _PhaseFailed("grasp", f"receiver refused the descent: {command.reason}")
        self._wait(receiver)
        if correct:
            self.correction.refine(receiver)
        return self._close(receiver)

    def _close(self, receiver: Arm) -> np.ndarray:
        """Close the receiver's jaws where they are; where the encoders put their middle then
        (world, m, (3,))."""
        p_world_jaws = LND_JAW.grip_point(receiver.measured_cp())
        self._emit("close", receiver.name)
        receiver.jaw_move(LND_JAW.closed_rad)
        self._wait(receiver)
        return p_world_jaws

    def _back_off(self, receiver: Arm) -> None:
        """Open the receiver's jaws and lift them clear of the wire."""
        receiver.jaw_move(LND_JAW.open_rad)
        self._wait(receiver)
        along_approach(receiver, -self.config.approach_m)
        self._wait(receiver)

    def _reopen_in_place(self, receiver: Arm) -> tuple[np.ndarray, np.ndarray]:
        """Open the jaws where they closed on nothing, refine at the grasp height and close
        there; how the refinement moved the jaws and where the encoders put their middle as
        they closed (world, m, (3,) each)."""
        receiver.jaw_move(LND_JAW.open_rad)
        self._wait(receiver)
        before = LND_JAW.grip_point(receiver.measured_cp())
        self._emit("look", receiver.name, text="the jaws closed on nothing; looking again where they are")
        self.correction.refine(receiver)
        moved = LND_JAW.grip_point(receiver.measured_cp()) - before
        return moved, self._close(receiver)

    def _verify(
        self,
        giver: Arm,
        receiver: Arm,
        verify: VerifyConfig,
        planned: np.ndarray,
        p_close: np.ndarray,
    ) -> None:
        """The verified grasp's checks and retries after the first close (`VerifyConfig`):
        `planned` the first close's planned grasp point, `p_close` where the encoders put the
        jaws as they closed (world, m, (3,) each)."""
        closes = 0

        def verdict() -> GraspCheck:
            """The check after a close, said as that close's verdict."""
            nonlocal closes
            check = self.check(receiver)
            self._emit("verify", receiver.name, iteration=closes, text=check.reason)
            closes += 1
            return check

        check = verdict()
        if check.held:
            return
        moved = np.zeros(3)
        if verify.reopen_in_place and not check.jaws_stopped:
            moved, p_close = self._reopen_in_place(receiver)
            if verdict().held:
                return
        for offset_m in verify.search_offsets_m:
            self._back_off(receiver)
            point, tangent = self._plan_grasp(giver)
            across = across_wire_horizontal(tangent)
            if float(moved @ across) < 0.0:
                across = -across  # the first offset toward where the refinement moved the jaws
            self._close_on(
                receiver, point, tangent, p_close + (point - planned) + offset_m * across, correct=False
            )
            if verdict().held:
                return
        for _ in range(verify.fresh_attempts):
            self._back_off(receiver)
            self._close_on(receiver, *self._plan_grasp(giver))
            if verdict().held:
                return
        self._back_off(receiver)
        raise _PhaseFailed(
            "verify", f"the receiver missed the wire {closes} times; the giver still holds the needle"
        )

    def _grasp(self, giver: Arm, receiver: Arm) -> None:
        cfg = self.config
        point, tangent = self._plan_grasp(giver)
        p_close = self._close_on(receiver, point, tangent)
        if cfg.verify is not None:
            self._verify(giver, receiver, cfg.verify, point, p_close)
        self._emit("release", giver.name)
        giver.jaw_move(LND_JAW.open_rad)
        self._wait(giver)
        along_approach(receiver, -cfg.lift_m)
        self._wait(receiver)
        giver.move_jp(self.home_jp[giver.name])
        self._wait(giver)
        held = self.receiver_holds(receiver)
        self._emit("check", receiver.name, text="holds the needle" if held else "needle not in its jaws")
        if not held:
            raise _PhaseFailed("check", "the receiver does not hold the needle")

    def check(self, receiver: Arm, state: NeedleState | None = None) -> GraspCheck:
        """Whether `receiver` holds the needle (`houston.control.grasp_check`), from its measured
        jaw angle and a view of the needle (`state`, or a fresh one)."""
        if state is None:
            state = self.hold_observer.observe(receiver)
        return check_grasp(
            receiver.jaw_measured(), state, receiver.measured_cp(), self.observer.radius_m, self.config.check
        )

    def receiver_holds(self, receiver: Arm) -> bool:
        """The hold check after the giver opened (`check`). If the needle is not seen where the
        receiver lifted it (held edge-on to the camera, say), or is seen away from jaws that
        stopped on something, the receiver looks as a giver does in acquisition (home, then turns
        until RANSAC has enough inliers), where it starts the next handover anyway, and the
        check is made on that view."""
        state = self.hold_observer.observe(receiver)
        check = self.check(receiver, state)
        if not seen(state) or (check.jaws_stopped and not check.held):
            # Not seen, or seen away from jaws that stopped on something: a marginal fit where the
            # needle was lifted is as likely as a needle elsewhere, so look again from home.
            state = acquire(
                receiver, self.home_jp[receiver.name], self.hold_observer, self.config.presentation
            )
            check = self.check(receiver, state)
        return check.held

    def run(self, first_giver: str, n_max: int | None = None) -> list[HandoverResult]:
        """Hand the needle back and forth until a failure or N_max handovers."""
        results: list[HandoverResult] = []
        giver = first_giver
        for _ in range(n_max or self.config.n_max):
            if self.stop.requested:
                break
            result = self.handover(giver)
            results.append(result)
            if not result.success:
                break
            giver = result.receiver
        return results
