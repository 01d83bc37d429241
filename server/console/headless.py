"""The console's headless core: every operator action as a Python call, run on one control
worker, and a snapshot of what the console shows (`status.py`). The browser's buttons, the arrow
keys and scripts all call these methods; none of them touches the arms or cameras from its own
thread. Its settings: `console_config.py`.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from houston.control.calibrate import CAMERA_NAMES, CalibrationConfig, CameraName, register_arms
from houston.control.crops import AXES, CROPS, crop_roi, jaw_point
from houston.control.demos import DemoDataset, OperatorLabeller
from houston.control.handover import PHASES, HandoverController
from houston.control.handover_config import HandoverConfig
from houston.control.handover_events import HandoverEvent
from houston.control.methods import WeightSet, build_controller, method
from houston.control.needle_observer import Observer
from houston.control.read_listeners import ListenedCamera, ListenedObserver
from houston.core.bench import read_bench_text
from houston.core.calibration_target import CharucoTarget
from houston.core.errors import ConfigError, Stopped
from houston.core.interfaces import Camera, CameraImage
from houston.core.needle_state import NeedleState
from houston.core.records import write_atomically
from houston.core.rig import Rig
from houston.core.transforms import inv_T
from houston.perception.pair_folder import GripperFile, next_snapshot_folder, write_pair_folder
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.status import (
    JOB_DONE,
    JOB_STOPPED,
    CalibrationProgress,
    ConsoleStatus,
    ServoSample,
    Tally,
    job_ended,
)
from houston.server.console.teaching import TrainedPolicies, TrainingProgress, train_receiver
from houston.server.console.worker import ControlWorker
from houston.server.datasets.registration import registration_of
from houston.sim.configurations import N_CONFIGURATIONS
from houston.sim.needle import needle_by_id

__all__ = ["SERVO_HISTORY", "HeadlessConsole"]

# Servo iterations the console keeps for its plots (the latest job's).
SERVO_HISTORY = 500


@dataclass
class _Seen:
    """The latest things the controller saw (written by the control thread)."""

    needle: NeedleState | None = None
    target: np.ndarray | None = None
    images: dict[str, CameraImage] = field(default_factory=dict)
    events: deque[str] = field(default_factory=lambda: deque(maxlen=200))
    servo: deque[ServoSample] = field(default_factory=lambda: deque(maxlen=SERVO_HISTORY))


class HeadlessConsole:
    """The operator's actions on two arms and three cameras (simulator or robot)."""

    def __init__(
        self,
        rig: Rig,
        config: ConsoleConfig | None = None,
        on_notify: Callable[[str, str], None] | None = None,
    ) -> None:
        self.config = config or ConsoleConfig()
        self.seen = _Seen()
        self.cameras: dict[str, Camera] = {
            name: ListenedCamera(name, cam, lambda n, _, image: self.seen.images.__setitem__(n, image))
            for name, cam in rig.cameras.items()
        }
        self.rig = replace(rig, cameras=self.cameras)
        self._status = ConsoleStatus(method=self.config.method)
        self._lock = threading.Lock()
        self._notify = on_notify
        self.worker = ControlWorker(self._job_done)
        self.dataset = DemoDataset(self.config.demos)
        self._counts: dict[tuple[str, str], int] | None = None
        self._radius_m = needle_by_id(1).radius_m
        self.weights = self.config.weights
        self._previous_weights: list[WeightSet] = []  # what Use these weights replaced, newest last
        self._trained: TrainedPolicies | None = None
        self.controller = self._make_controller()

    # ------------------------------------------------------------------ state
    def status(self) -> ConsoleStatus:
        grasp = self.weights.grasp
        with self._lock:
            return replace(
                self._status,
                job=self.worker.running,
                grasp_weights="shipped" if grasp is None else str(grasp),
            )

    def _update(self, **fields: object) -> None:
        with self._lock:
            self._status = replace(self._status, **fields)  # type: ignore[arg-type]  # fields are ConsoleStatus's

    def _ended(self, name: str, how: str) -> None:
        with self._lock:
            self._status = job_ended(self._status, name, how)

    def _job_done(self, name: str, error: BaseException | None) -> None:
        if error is not None:
            self._update(message=f"{name} failed: {error}")
            if self._notify is not None:
                self._notify(f"{name} failed", str(error))

    def _on_event(self, e: HandoverEvent) -> None:
        self.seen.events.append(f"{e.arm} {e.phase} {e.iteration} {e.text}".strip())
        if e.T_world_target is not None:
            self.seen.target = e.T_world_target
        fields: dict[str, object] = {"phase": e.phase, "arm": e.arm, "iteration": e.iteration}
        if np.isfinite(e.update_size):
            fields["update_size"] = e.update_size
            self.seen.servo.append(ServoSample(e.phase, e.arm, float(e.update_size), int(e.inliers)))
        if e.inliers:
            fields["inliers"] = e.inliers
        if e.phase == "failed":
            fields["last_failure"] = e.text
        self._update(**fields)

    def _tap(self, observer: Observer) -> Observer:
        return ListenedObserver(observer, lambda state: setattr(self.seen, "needle", state))

    def _make_controller(self) -> HandoverController:
        return build_controller(
            self.rig,
            self.status().method,
            self._radius_m,
            config=HandoverConfig(n_max=self.config.n_max),
            on_event=self._on_event,
            wrap_observer=self._tap,
            weights=self.weights,
        )

    def set_method(self, name: str) -> None:
        """Use method `name` (a key of `houston.control.methods.METHODS`) from the next action."""
        method(name)

        def job() -> None:
            self._update(method=name, message=f"method {name}")
            self.controller = self._make_controller()

        self._submit(f"method {name}", job)

    @property
    def receiver(self) -> str:
        """The arm that grasps next (and that labelling moves)."""
        return self.controller.other(self.status().giver)

    # ------------------------------------------------------------------ actions
    def _submit(self, name: str, fn: Callable[[], object]) -> None:
        def job() -> None:
            stop = self.controller.stop
            stop.clear()
            self.seen.servo.clear()
            self._update(message=f"{name} …", tally=None)
            try:
                fn()
            except Stopped:
                self._ended(name, JOB_STOPPED)
                return
            except Exception as exc:
                self._ended(name, f"failed: {exc}")
                raise
            self._ended(name, JOB_STOPPED if stop.requested else JOB_DONE)

        self.worker.submit(name, job)

    def reset(self, config_id: int = 0, needle_id: int = 1, seed: int = 0, giver: str = "PSM1") -> None:
        """Put the needle in `giver`'s jaws in one of the 28 start configurations (simulator)."""
        sim = self.rig.sim
        if sim is None:
            raise ConfigError("reset needs the simulator; on a robot, place the needle by hand")
        if not 0 <= config_id < N_CONFIGURATIONS or giver not in self.rig.arms:
            raise ConfigError(f"reset: configuration 0..{N_CONFIGURATIONS - 1} and giver PSM1/PSM2")
        radius = needle_by_id(needle_id).radius_m

        def job() -> None:
            sim.reset(config_id, needle_id, seed, giver)
            self._radius_m = radius
            self.controller = self._make_controller()
            self.seen.needle = None
            self._update(
                giver=giver,
                needle_id=needle_id,
                config_id=config_id,
                handovers=0,
                phase="reset",
                last_failure="",
                message=f"reset to configuration {config_id}, needle {needle_id}",
            )

        self._submit("reset", job)

    def run_phase(self, phase: str) -> None:
        """One phase (acquire, present, position or grasp) with the current giver."""
        if phase not in PHASES:
            raise ConfigError(f"unknown phase {phase!r}; expected one of {', '.join(PHASES)}")

        def job() -> None:
            result = self.controller.phase(phase, self.status().giver)
            self._after(
                result.success and phase == "grasp", f"{phase}: {'done' if result.success else result.reason}"
            )

        self._submit(phase, job)

    def handover(self, count: int = 1) -> None:
        """Full handovers, up to `count` in a row (stops at the first failure)."""
        if count < 1:
            raise ConfigError(f"handovers: count must be >= 1, got {count}")

        def job() -> None:
            tally = Tally(count)
            for k in range(count):
                giver = self.status().giver
                result = self.controller.handover(giver)
                tally = tally.plus(f"{k + 1}: {giver}", result.success)
                self._update(tally=tally if count > 1 else None)
                self._after(
                    result.success, f"handover {k + 1}/{count}: {'done' if result.success else result.reason}"
                )
                if result.success and self.controller.stop.requested:
                    # The stop came between two handovers: none was running to end as stopped.
                    self._on_event(HandoverEvent("stopped", giver, text=f"after handover {k + 1}/{count}"))
                if not result.success or self.controller.stop.requested:
                    break

        self._submit("handover" if count == 1 else f"{count} handovers", job)

    def grid(self, needle_id: int = 1, seed: int = 0) -> None:
        """One handover in every configuration, both directions (simulator)."""
        sim = self.rig.sim
        if sim is None:
            raise ConfigError("the grid needs the simulator")

        def job() -> None:
            self._radius_m = needle_by_id(needle_id).radius_m
            self.controller = self._make_controller()
            tally = Tally(len(self.rig.arms) * N_CONFIGURATIONS)
            self._update(tally=tally)
            for giver in self.rig.arms:
                for config_id in range(N_CONFIGURATIONS):
                    if self.controller.stop.requested:
                        return
                    sim.reset(config_id, needle_id, seed, giver)
                    self._update(giver=giver, config_id=config_id, needle_id=needle_id)
                    success = self.controller.handover(giver).success
                    tally = tally.plus(f"{giver} {config_id}", success)
                    self._update(
                        tally=tally, message=f"grid: {tally.successes}/{tally.done} handovers succeeded"
                    )

        self._submit("grid", job)

    def snapshot(self, root: Path, on_saved: Callable[[Path], None] | None = None) -> None:
        """Save the stereo pair as the cameras see it now into the next free `root`/pair_NNNN
        (the folder `houston label masks` and the Masks tab read), with the holding arm's encoder
        position in the left optical frame and the needle's radius; then `on_saved(folder)`."""

        def job() -> None:
            left, right = self.cameras["stereo_left"], self.cameras["stereo_right"]
            image_l, image_r = left.read(), right.read()
            holder = self.status().giver
            T_left_tool = inv_T(left.T_world_camera) @ self.controller.arms[holder].measured_cp()
            gripper = GripperFile(T_left_tool[:3, 3], self._radius_m, holder, left.info.frame_id)
            folder = next_snapshot_folder(root)
            write_pair_folder(folder, image_l.rgb, image_r.rgb, left.info, right.info, gripper)
            self._update(message=f"snapshot: {folder.name} in {root}")
            if on_saved is not None:
                on_saved(folder)

        self._submit("snapshot", job)

    def calibrate(
        self, arm: str, camera: CameraName = "stereo", poses: int = CalibrationConfig.poses
    ) -> None:
        """Register `arm` (or both) to `camera` with the plate in its jaws (the simulator puts it
        there), `poses` poses each; the bench file with the arms where the camera saw them goes to
        `config.registered_bench`. Stop halts it like any motion."""
        arms = tuple(self.rig.arms) if arm == "both" else (arm,)
        if any(name not in self.rig.arms for name in arms) or camera not in CAMERA_NAMES:
            raise ConfigError(f"calibrate: arm PSM1, PSM2 or both and camera {' or '.join(CAMERA_NAMES)}")
        plan = CalibrationConfig(poses=poses)
        if self.rig.sim is None and len(arms) > 1:
            raise ConfigError("calibrate: on a robot one arm at a time, the plate in its jaws")

        def job() -> None:
            progress = CalibrationProgress(len(arms) * plan.poses)
            self._update(calibration=progress)

            def say(line: str) -> None:
                nonlocal progress
                progress = replace(progress, done=progress.done + 1)
                self._update(calibration=progress, message=f"calibrate: {line}")

            rig = replace(self.rig, arms=self.controller.arms)  # motions that honour Stop
            stop = self.controller.stop
            try:
                runs = register_arms(
                    rig, arms, (camera,), self.rig.bench, CharucoTarget(), plan, say, lambda: stop.requested
                )
            except Stopped as exc:
                self._update(message=f"calibrate stopped ({exc}); nothing written")
                return
            result = registration_of(runs, self.rig.bench, read_bench_text(self.config.bench))
            out = self.config.registered_bench
            if result.worse:
                lines = (
                    *result.lines(),
                    f"{out} not written: on poses no fit saw, the new file is not better than the bench "
                    "file in use",
                )
                self._update(calibration=replace(progress, lines=lines), message="calibrate: nothing written")
                return
            write_atomically(out, result.bench_text)
            lines = (
                *result.lines(),
                f"wrote {out}: every command takes it with --bench (the console too, restarted); "
                "Reset before the next handover",
            )
            self._update(calibration=replace(progress, lines=lines), message=f"calibrate: wrote {out}")

        self._submit("calibrate", job)

    # ------------------------------------------------------------------ teaching
    def train(self, epochs: int | None = None) -> None:
        """Train the receiver's pi_x and pi_y from the demonstrations so far (`epochs` per member;
        none: the config's) into a new folder of grasp policies; Stop ends it, nothing changes."""
        arm = self.receiver
        cfg = self.config.training if epochs is None else replace(self.config.training, epochs=epochs)

        def job() -> None:
            progress = TrainingProgress(arm, len(AXES) * cfg.members * cfg.epochs)
            self._update(training=progress)
            stop = self.controller.stop

            def tick(done: int, total: int) -> None:
                self._update(training=replace(progress, done=done, total=total))
                stop.check()

            try:
                trained = train_receiver(
                    self.config.demos, self.config.trained_grasp, self.weights.grasp, arm, cfg, tick
                )
            except Stopped:
                self._update(message="training stopped; the grasp policies in use are unchanged")
                return
            self._trained = trained
            done = replace(progress, done=progress.total, result=trained)
            self._update(
                training=done, message=f"trained {arm}'s grasp policies: Use these weights to try them"
            )

        self._submit("train", job)

    def use_weights(self) -> None:
        """Put the last trained grasp policies to work (between handovers); the ones in use are
        kept for Restore."""
        trained = self._trained
        if trained is None:
            raise ConfigError("use weights: nothing trained yet (Train first)")

        def job() -> None:
            self._previous_weights.append(self.weights)
            self._switch(replace(self.weights, grasp=trained.folder))

        self._submit("use weights", job)

    def restore_weights(self) -> None:
        """Go back to the grasp policies that the last Use these weights replaced."""
        if not self._previous_weights:
            raise ConfigError("restore: no earlier grasp policies to go back to")

        def job() -> None:
            self._switch(self._previous_weights.pop())

        self._submit("restore weights", job)

    def _switch(self, weights: WeightSet) -> None:
        self.weights = weights
        self.controller = self._make_controller()
        self._update(message=f"grasp policies in use: {self.status().grasp_weights}")

    def stop(self) -> None:
        """Halt motion at once (always allowed, from any thread)."""
        self.controller.request_stop()
        self._update(message="stop requested: arms holding")

    def _after(self, handed_over: bool, message: str) -> None:
        status = self.status()
        if handed_over:
            self._update(
                giver=self.controller.other(status.giver), handovers=status.handovers + 1, message=message
            )
        else:
            self._update(message=message)

    # ------------------------------------------------------------------ labelling
    def label(self, axis: str, direction: int) -> None:
        """Record the receiver's current crop with an arrow's direction, then step that way."""
        if axis not in AXES or direction not in (-1, 1):
            raise ConfigError(f"arrow: axis x or y and direction +1 or -1, got {axis!r}, {direction!r}")
        labeller = OperatorLabeller(
            self.dataset, self.controller.arms[self.receiver], self.cameras, self.config.label_step_m
        )

        def job() -> None:
            labeller.press(axis, direction)
            self._counts = None

        self._submit("label", job)

    def undo_label(self) -> None:
        """Forget the last label."""

        def job() -> None:
            self.dataset.undo_last()
            self._counts = None

        self._submit("undo label", job)

    def label_counts(self) -> dict[tuple[str, str], int]:
        """Labelled crops per (arm, axis) (read from disk once, then after each label or undo)."""
        counts = self._counts
        if counts is None:
            counts = {(a, x): 0 for a in self.rig.arms for x in AXES}
            for e in self.dataset.entries():
                counts[(e["arm"], e["axis"])] = counts.get((e["arm"], e["axis"]), 0) + 1
            self._counts = counts
        return dict(counts)

    def refresh_crops(self) -> None:
        """Read the receiver's ego-centric crops (for the labelling panel)."""

        def job() -> None:
            arm = self.controller.arms[self.receiver]
            for axis in AXES:
                spec = CROPS[axis]
                camera = self.cameras[spec.camera]
                camera.read(crop_roi(camera, jaw_point(arm), spec))

        self._submit("refresh", job)

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop motion and the control worker (its thread is a daemon: a job stuck on a dead
        bus is left behind after `timeout_s`)."""
        self.stop()
        self.worker.close(timeout_s)
