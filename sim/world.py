"""The simulated bench: two PSMs, a needle, a table and the cameras in one pybullet world.

Arms are kinematic (their joints follow the motors through the cable-error model); the needle
is rigidly attached to every jaw that grasped it and is a free rigid body, falling under gravity,
when none holds it. Time is simulated: nothing moves between calls to `step`.

Poses are (4, 4) in the world frame (m), joints rad and m, times simulated seconds. Each arm's
state is a `houston.sim.arm_state.ArmState`; the table, distractors and the needle's body are
built by `houston.sim.scene_bodies`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from houston.sim.pybullet_silence import c_output_silenced

__all__ = ["NEEDLE_CENTRELINE_POINTS", "SceneSnapshot", "SimOptions", "SimWorld"]

with c_output_silenced():
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

from houston.core.bench import ARM_NAMES, BenchConfig, load_bench_config
from houston.core.calibration_target import CharucoTarget
from houston.core.errors import ConfigError
from houston.core.interfaces import Roi
from houston.core.psm import PsmKinematics
from houston.core.safety import CommandLimits
from houston.core.tool import LND_JAW
from houston.core.transforms import R_to_quat_xyzw, inv_T, make_T, quat_xyzw_to_R
from houston.core.urdf import JAW_JOINTS, psm_urdf_path
from houston.sim.arm_state import ArmState
from houston.sim.cable_error import CableErrorConfig, CableErrorModel
from houston.sim.calib_plate import HeldPlate, plate_mesh
from houston.sim.calibration_error import CameraCalibrationError
from houston.sim.configurations import StartConfiguration, T_jaw_needle
from houston.sim.grasp import GraspRule, caught_points, grasp_offset
from houston.sim.jaw_encoder import JawEncoder, JawEncoderConfig
from houston.sim.look import Look
from houston.sim.motion import TrajectoryLimits
from houston.sim.needle import NeedleSpec, needle_by_id
from houston.sim.pinhole import CameraModel, camera_from_config, stereo_pair_from_config
from houston.sim.pybullet_appearance import PybulletAppearance
from houston.sim.render_interface import Renderer, RenderResult
from houston.sim.renderers import make_renderer
from houston.sim.scene_bodies import load_table_texture, make_distractor, make_needle_body, make_table

log = logging.getLogger(__name__)

NEEDLE_CENTRELINE_POINTS = 240


@dataclass(frozen=True)
class SimOptions:
    """Simulator settings beyond the bench geometry (`trajectory`: the dVRK's trajectory limits,
    which every arm and jaw motion follows, `houston.sim.motion`; `look`: the renderer, and its
    appearance's seed, that every camera read is drawn by, `houston.sim.look`; a world given its
    own renderer draws by that one, in the look's seed)."""

    cable: CableErrorConfig = field(default_factory=CableErrorConfig)
    grasp: GraspRule = field(default_factory=GraspRule)
    limits: CommandLimits = field(default_factory=CommandLimits)
    trajectory: TrajectoryLimits = field(default_factory=TrajectoryLimits)
    camera_calibration: CameraCalibrationError = field(default_factory=CameraCalibrationError)
    jaw_encoder: JawEncoderConfig = field(default_factory=JawEncoderConfig)
    look: Look = field(default_factory=Look)
    believed_bench: BenchConfig | None = None
    """the bench file the controller is given (its arms' bases, its cameras' poses), where it
    differs from the simulator's own (a bench not calibrated, or calibrated); none: the same"""


@dataclass(frozen=True)
class SceneSnapshot:
    """What a render shows, at simulated time `time_s` (s): the needle (id) and scene style, each
    arm's true joints (6,) (rad, m) and jaw angle (rad), the true needle pose (4, 4), and the
    calibration plate held (none: no plate). Small and picklable: a render worker in another
    process draws the same scene from it."""

    time_s: float
    needle_id: int
    style: PybulletAppearance
    q_true: dict[str, np.ndarray]
    jaw_rad: dict[str, float]
    T_world_needle: np.ndarray
    plate: HeldPlate | None = None


class SimWorld:
    """The bench in pybullet (headless). Use `reset` to start a trial.

    `bench`: its geometry (none: `load_bench_config()`); `options`: the simulator's settings (none:
    the defaults); `renderer`: what draws every camera read (`render`), the options' look's seed
    picking its appearance (none: the look's renderer, `houston.sim.renderers.make_renderer`)."""

    def __init__(
        self,
        bench: BenchConfig | None = None,
        options: SimOptions | None = None,
        renderer: Renderer | None = None,
    ) -> None:
        self.bench = bench or load_bench_config()
        self.options = options or SimOptions()
        self.renderer = renderer or make_renderer(self.options.look.renderer)
        self.kinematics = PsmKinematics()
        with c_output_silenced():
            self.p = BulletClient(connection_mode=pybullet.DIRECT)
        self.p.setGravity(0, 0, -self.bench.world.gravity_m_s2)
        self.p.setTimeStep(self.bench.world.physics_dt_s)
        self.dt_s = self.bench.world.physics_dt_s
        self.time_s = 0.0
        self.style = PybulletAppearance()
        self._table = make_table(self.p, self.bench.world.table_size_m)
        self._texture_cache: dict[int | None, int] = {}
        self._tool_tint = PybulletAppearance().tool_tint  # the URDF's own colours
        urdf = str(psm_urdf_path())
        self.believed_bench = self.options.believed_bench or self.bench
        self.arms: dict[str, ArmState] = {}
        for i, name in enumerate(ARM_NAMES):
            mount = self.bench.arm(name)
            T = mount.T_world_base
            uid = self.p.loadURDF(
                urdf, T[:3, 3].tolist(), R_to_quat_xyzw(T[:3, :3]).tolist(), useFixedBase=True
            )
            for link in range(-1, self.p.getNumJoints(uid)):
                self.p.setCollisionFilterGroupMask(uid, link, 0, 0)
            self.arms[name] = ArmState(
                i,
                T,
                np.array(mount.home_jp),
                uid,
                self.p,
                self.options.trajectory,
                self.options.cable,
                self.options.jaw_encoder,
                self.options.grasp,
            )
            self.arms[name].T_world_base_believed = self.believed_bench.arm(name).T_world_base
        left, right = stereo_pair_from_config(self.bench.stereo)
        overhead = camera_from_config(self.bench.overhead)
        # What the controller is told: the believed bench file's poses (the simulator's own when
        # it is given none).
        told = (
            *stereo_pair_from_config(self.believed_bench.stereo),
            camera_from_config(self.believed_bench.overhead),
        )
        self.calibrated_T_world_camera = {c.name: c.T_world_camera.copy() for c in told}
        # Rendering happens where the cameras really are: the calibrated pose moved by the
        # calibration error, one rigid offset per rig (the stereo pair moves as one).
        E_stereo = self.options.camera_calibration.T_calibrated_true(0)
        E_overhead = self.options.camera_calibration.T_calibrated_true(1)
        T_left_right = make_T(p=np.array([self.bench.stereo.baseline_m, 0.0, 0.0]))
        true_left = left.T_world_camera @ E_stereo
        self.cameras: dict[str, CameraModel] = {
            left.name: replace(left, T_world_camera=true_left),
            right.name: replace(right, T_world_camera=true_left @ T_left_right),
            overhead.name: replace(overhead, T_world_camera=overhead.T_world_camera @ E_overhead),
        }
        self.needle: NeedleSpec = needle_by_id(1)
        self._needle_uid: int | None = None
        self._needle_com: np.ndarray = np.eye(4)
        self._centreline = self.needle.centreline(NEEDLE_CENTRELINE_POINTS)
        self._distractors: list[int] = []
        self.holders: dict[str, np.ndarray] = {}
        self.plate: HeldPlate | None = None  # the calibration plate held, if any
        self._plate_uid = -1  # its pybullet body
        self.configuration: StartConfiguration | None = None
        self.needle_id = 1
        self.seed = 0

    # ------------------------------------------------------------------ scene building
    def _apply_style(self, style: PybulletAppearance) -> None:
        self.style = style
        key = hash((style.texture_seed, style.table_rgb, style.texture_contrast, style.texture_pattern))
        if key not in self._texture_cache:
            self._texture_cache[key] = load_table_texture(self.p, style, key)
        self.p.changeVisualShape(self._table, -1, textureUniqueId=self._texture_cache[key])
        self._tint_tools(style.tool_tint)
        for uid in self._distractors:
            self.p.removeBody(uid)
        self._distractors = []
        rng = np.random.default_rng(style.distractor_seed)
        for _ in range(style.distractors):
            self._distractors.append(make_distractor(self.p, rng))

    def _tint_tools(self, tint: tuple[float, float, float]) -> None:
        """Every arm link's colour: its URDF colour times `tint` (unchanged tints are not sent)."""
        if tint == self._tool_tint:
            return
        self._tool_tint = tint
        for arm in self.arms.values():
            for link, rgba in arm.link_rgba.items():
                rgb = np.clip(np.asarray(rgba[:3]) * tint, 0.0, 1.0)
                self.p.changeVisualShape(arm.uid, link, rgbaColor=[*rgb.tolist(), rgba[3]])

    def _make_needle(self, needle: NeedleSpec) -> None:
        if self._needle_uid is not None:
            self.p.removeBody(self._needle_uid)
        self.needle = needle
        self._centreline = needle.centreline(NEEDLE_CENTRELINE_POINTS)
        com = self._centreline.mean(axis=0)
        self._needle_com = make_T(p=com)
        self._needle_uid = make_needle_body(self.p, needle, com)

    # ------------------------------------------------------------------ trials
    def reset(
        self,
        config_id: int,
        needle_id: int = 1,
        seed: int = 0,
        giver: str = "PSM1",
        style: PybulletAppearance | None = None,
    ) -> None:
        """Start a trial: arms at home, the giver holding the needle in configuration
        `config_id` (0..27), cable-error state and noise drawn from `seed`."""
        configuration = StartConfiguration.from_id(config_id)
        needle = needle_by_id(needle_id)
        if giver not in ARM_NAMES:
            raise ConfigError(f"giver: unknown arm {giver!r}; expected one of {ARM_NAMES}")
        self.configuration = configuration
        self.needle_id = needle_id
        self.seed = seed
        self.time_s = 0.0
        self.set_needle(needle)
        self._apply_style(style or PybulletAppearance())
        for name, arm in self.arms.items():
            arm.cable = CableErrorModel(self.options.cable, arm.index, seed)
            arm.encoder = JawEncoder(self.options.jaw_encoder, arm.index, seed)
            arm.motion.reset(arm.home)
            arm.cable.reset(arm.home)
            arm.q_true = arm.cable.true_joints(arm.home)
            holding = name == giver
            arm.held_angle = self.options.grasp.held_angle_rad(
                LND_JAW.grip_depth_m, needle.wire_diameter_m / 2
            )
            angle = arm.held_angle if holding else LND_JAW.open_rad
            arm.jaw.reset(np.array([angle]))
            arm.jaw_peak = angle
        self.holders = {giver: T_jaw_needle(configuration, needle, LND_JAW.grip_depth_m)}
        self._sync_needle_body()

    @property
    def distractor_ids(self) -> tuple[int, ...]:
        """pybullet ids of the distractor objects in the scene."""
        return tuple(self._distractors)

    def set_needle(self, needle: NeedleSpec) -> None:
        """Use another needle (for perception data); it is free until `place_needle`."""
        if needle != self.needle or self._needle_uid is None:
            self._make_needle(needle)

    def place_needle(self, T_world_needle: np.ndarray) -> None:
        """Put the needle at a pose, held by no jaw (ground-truth manipulation for data
        generation; it falls once time advances)."""
        self.holders = {}
        self._set_needle_body(T_world_needle)

    def teleport_arm(self, arm_name: str, q_enc: np.ndarray) -> None:
        """Put an arm's motors at q_enc at once, the needle following its jaw if held (for data
        generation and tests; commands go through SimArm)."""
        arm = self.arms[arm_name]
        arm.motion.reset(np.asarray(q_enc, dtype=float))
        arm.cable.reset(arm.motion.q, self.step_index)
        arm.q_true = arm.cable.true_joints(arm.motion.q)

    def T_world_tool_true(self, arm_name: str) -> np.ndarray:
        """Where the control point of an arm really is (4, 4), ground truth."""
        arm = self.arms[arm_name]
        return arm.T_world_base @ self.kinematics.forward(arm.q_true)

    def T_world_needle(self) -> np.ndarray:
        """True pose of the needle frame (4, 4), ground truth."""
        if self.holders:
            name, T_jaw_n = next(iter(self.holders.items()))
            return self.T_world_tool_true(name) @ T_jaw_n
        pos, quat = self.p.getBasePositionAndOrientation(self._needle_uid)
        T_world_com = make_T(quat_xyzw_to_R(np.array(quat)), np.array(pos))
        return T_world_com @ inv_T(self._needle_com)

    def needle_points_world(self) -> np.ndarray:
        """True centreline points of the needle (N, 3) in the world, ground truth."""
        T = self.T_world_needle()
        return self._centreline @ T[:3, :3].T + T[:3, 3]

    def _sync_needle_body(self) -> None:
        self._set_needle_body(self.T_world_needle())

    def _set_needle_body(self, T_world_needle: np.ndarray) -> None:
        T_world_com = T_world_needle @ self._needle_com
        self.p.resetBasePositionAndOrientation(
            self._needle_uid,
            T_world_com[:3, 3].tolist(),
            R_to_quat_xyzw(T_world_com[:3, :3]).tolist(),
        )
        self.p.resetBaseVelocity(self._needle_uid, [0, 0, 0], [0, 0, 0])

    def hold_plate(self, arm_name: str, target: CharucoTarget, T_tool_target: np.ndarray) -> None:
        """Put the calibration plate of `target` into the jaws of `arm_name`, the target frame
        at `T_tool_target` (4, 4) in its control frame (truly: the jaws' true pose); drawn by
        both renderers, touching nothing. Any plate held before is taken away."""
        if arm_name not in self.arms:
            raise ConfigError(f"hold_plate: unknown arm {arm_name!r}")
        self.release_plate()
        obj, png = plate_mesh(target)
        visual = self.p.createVisualShape(pybullet.GEOM_MESH, fileName=str(obj), rgbaColor=[1, 1, 1, 1])
        self._plate_uid = self.p.createMultiBody(0, -1, visual, [0, 0, 0.5])
        self.p.changeVisualShape(self._plate_uid, -1, textureUniqueId=self.p.loadTexture(str(png)))
        self.plate = HeldPlate(arm_name, target, np.asarray(T_tool_target, float).copy())
        self._sync_plate()

    def release_plate(self) -> None:
        """Take the calibration plate away (nothing if none is held)."""
        if self.plate is not None:
            self.p.removeBody(self._plate_uid)
            self.plate, self._plate_uid = None, -1

    def T_world_plate(self) -> np.ndarray:
        """Where the held plate's target frame truly is (4, 4), ground truth; ConfigError if none."""
        if self.plate is None:
            raise ConfigError("no calibration plate is held")
        return self.T_world_tool_true(self.plate.arm) @ self.plate.T_tool_target

    def _sync_plate(self) -> None:
        if self.plate is not None:
            T = self.T_world_plate()
            self.p.resetBasePositionAndOrientation(
                self._plate_uid, T[:3, 3].tolist(), R_to_quat_xyzw(T[:3, :3]).tolist()
            )

    # ------------------------------------------------------------------ time
    @property
    def step_index(self) -> int:
        """Physics steps since the trial's reset: the simulated instant that keyed noise is drawn
        for (`houston.sim.instant_noise`)."""
        return max(0, round(self.time_s / self.dt_s))

    def step(self, n: int = 1) -> None:
        """Advance simulated time by n physics steps."""
        for _ in range(n):
            for name, arm in self.arms.items():
                arm.motion.step(self.dt_s)
                arm.q_true = arm.cable.true_joints(arm.motion.q)
                previous = float(arm.jaw.q[0])
                arm.jaw.step(self.dt_s)
                self._update_grasp(name, arm, previous)
            if not self.holders:
                self.p.stepSimulation()
            self.time_s += self.dt_s

    def _update_grasp(self, name: str, arm: ArmState, previous: float) -> None:
        rule = self.options.grasp
        angle = float(arm.jaw.q[0])
        if angle > previous:
            arm.jaw_peak = angle
        if name in self.holders:
            if angle > rule.release_angle_rad:
                T_world_needle = self.T_world_needle()
                del self.holders[name]
                if not self.holders:
                    self._set_needle_body(T_world_needle)
            elif angle < arm.held_angle:
                arm.jaw.q[0] = arm.held_angle  # the wire blocks the jaws
            return
        if previous >= rule.contact_angle_rad > angle:
            T_world_tool = self.T_world_tool_true(name)
            T_tool_world = inv_T(T_world_tool)
            pts = self.needle_points_world() @ T_tool_world[:3, :3].T + T_tool_world[:3, 3]
            caught = caught_points(pts, arm.jaw_peak, self.needle.wire_diameter_m / 2, rule)
            offset = grasp_offset(pts, caught, rule)
            if offset is None:
                return
            T_world_needle = self.T_world_needle()
            if not self.holders:
                T_world_needle = T_world_tool @ make_T(p=offset) @ T_tool_world @ T_world_needle
            self.holders[name] = T_tool_world @ T_world_needle
            depth_m = float(pts[caught, 2].mean())
            arm.held_angle = rule.held_angle_rad(depth_m, self.needle.wire_diameter_m / 2)
            arm.jaw.q[0] = arm.held_angle
            self._sync_needle_body()
            log.debug("%s grasped the needle (%d points between the jaws)", name, int(caught.sum()))

    def run_until(self, done: Callable[[], object], timeout_s: float) -> bool:
        """Step until `done()` is true (True) or `timeout_s` of simulated time passed (False)."""
        end = self.time_s + timeout_s
        while not done():
            if self.time_s >= end:
                return False
            self.step()
        return True

    # ------------------------------------------------------------------ rendering
    def snapshot(self) -> SceneSnapshot:
        """The scene as it is now, for `show` in another world."""
        return SceneSnapshot(
            self.time_s,
            self.needle_id,
            self.style,
            {name: arm.q_true.copy() for name, arm in self.arms.items()},
            {name: float(arm.jaw.q[0]) for name, arm in self.arms.items()},
            self.T_world_needle(),
            self.plate,
        )

    def show(self, snapshot: SceneSnapshot) -> None:
        """Pose this world as `snapshot` says, for rendering only: the needle is placed (held by
        no jaw), so this world is a mirror, not a trial to step."""
        self.needle_id = snapshot.needle_id
        self.set_needle(needle_by_id(snapshot.needle_id))
        if snapshot.style != self.style or not self._texture_cache:
            self._apply_style(snapshot.style)
        for name, arm in self.arms.items():
            arm.q_true = np.asarray(snapshot.q_true[name], dtype=float).copy()
            arm.jaw.reset(np.array([snapshot.jaw_rad[name]]))
        self.place_needle(snapshot.T_world_needle)
        if snapshot.plate is None:
            self.release_plate()
        elif not snapshot.plate.same(self.plate):
            self.hold_plate(snapshot.plate.arm, snapshot.plate.target, snapshot.plate.T_tool_target)
        self.time_s = snapshot.time_s

    def _sync_bodies(self) -> None:
        for arm in self.arms.values():
            for j, name in enumerate(n.name for n in self.kinematics.dh):
                self.p.resetJointState(arm.uid, arm.joint_index[name], float(arm.q_true[j]))
            half = float(arm.jaw.q[0]) / 2
            for sign, jaw in zip((1.0, -1.0), JAW_JOINTS, strict=True):
                self.p.resetJointState(arm.uid, arm.joint_index[jaw], sign * half)
        if self.holders:
            self._sync_needle_body()
        self._sync_plate()

    def render(self, camera: str, roi: Roi | None = None) -> RenderResult:
        """Render camera `camera` (or its window `roi`) as it truly is, by the world's renderer in
        the options' look's seed."""
        frame = round(self.time_s * 1e3)  # a new sensor noise every millisecond of simulated time
        return self.renderer.render(self, self.cameras[camera], roi, self.options.look.seed, frame=frame)

    def render_model(self, model: CameraModel, roi: Roi | None = None) -> RenderResult:
        """Render through any camera model (e.g. a displaced camera, for perception data)."""
        roi = roi or model.full_roi
        self._sync_bodies()
        s = self.style
        _, _, rgba, zbuf, seg = self.p.getCameraImage(
            roi.width,
            roi.height,
            viewMatrix=model.view_matrix(),
            projectionMatrix=model.projection_matrix(roi),
            renderer=pybullet.ER_TINY_RENDERER,
            lightDirection=list(s.light_direction),
            lightColor=list(s.light_color),
            lightDistance=s.light_distance_m,
            lightAmbientCoeff=s.ambient,
            lightDiffuseCoeff=s.diffuse,
            lightSpecularCoeff=s.specular,
            shadow=int(s.shadows),
        )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(roi.height, roi.width, 4)
        depth = model.depth_from_zbuffer(np.asarray(zbuf, dtype=np.float64).reshape(roi.height, roi.width))
        mask = np.asarray(seg).reshape(roi.height, roi.width) == self._needle_uid
        return RenderResult(rgba[:, :, :3].copy(), depth, mask, roi)

    def close(self) -> None:
        """Disconnect from pybullet."""
        self.p.disconnect()
