"""The robot's own probing of the wire: on a constructed scene (a stand-in arm whose jaws stop on
a wire at a known place, its encoders off by a known height-dependent amount) it finds where the
encoders see the wire, and how that moves with the arm's height."""

import numpy as np
import pytest

from houston.control.grasp_geometry import across_wire_horizontal, top_down_grasp
from houston.control.wire_probe import WireProbeConfig, find_wire
from houston.core.bench import load_bench_config
from houston.core.errors import ConfigError
from houston.core.interfaces import CommandResult, OperatingState
from houston.core.psm import PsmKinematics
from houston.core.tool import LND_JAW
from houston.core.transforms import inv_T, make_T

TANGENT = np.array([np.cos(0.3), np.sin(0.3), 0.0])
ACROSS = across_wire_horizontal(TANGENT)


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now_s(self) -> float:
        return self.t

    def elapse(self, duration_s: float) -> None:
        self.t += duration_s


class WireArm:
    """An arm over a straight horizontal wire through `wire` along TANGENT: its encoders put the
    tool `shift(h)` across the wire from where it truly is (h: the measured height); its jaws
    stop at 7 deg on the wire when it lies in their wedge, else close to the command."""

    name = "PSM2"

    def __init__(self, kinematics: PsmKinematics, wire: np.ndarray, shift, clock: Clock) -> None:
        arm = load_bench_config().arm("PSM2")
        self.T_world_base = arm.T_world_base
        self.kinematics, self.wire, self.shift, self.clock = kinematics, wire, shift, clock
        self.q = np.array(arm.home_jp, float)
        self.jaw = LND_JAW.open_rad
        self.peak = self.jaw
        self.closes = 0

    def operating_state(self):
        return OperatingState.ENABLED

    def measured_jp(self):
        return self.q.copy()

    def setpoint_jp(self):
        return self.q.copy()

    def measured_cp(self):
        return self.T_world_base @ self.kinematics.forward(self.q)

    def true_cp(self):
        T = self.measured_cp()
        return make_T(p=-self.shift(T[2, 3]) * ACROSS) @ T

    def jaw_measured(self):
        return self.jaw

    def move_jp(self, q):
        self.q = np.asarray(q, float)
        self.clock.elapse(0.2)
        return CommandResult(True, sent=self.q)

    servo_jp = move_jp

    def move_cp(self, T):
        return self.move_jp(self.kinematics.inverse(inv_T(self.T_world_base) @ T, self.q))

    servo_cp = move_cp

    def _caught(self) -> bool:
        T = self.true_cp()
        s = np.linspace(-0.005, 0.005, 101)
        pts = self.wire + s[:, None] * TANGENT
        local = (pts - T[:3, 3]) @ T[:3, :3]
        x, y, z = local.T
        inside = (np.abs(x) < LND_JAW.width_m / 2 + 0.0004) & (z > 0.0008) & (z < LND_JAW.length_m)
        return bool(np.any(inside & (np.abs(y) < z * np.tan(self.peak / 2))))

    def jaw_move(self, angle):
        angle = float(angle)
        if angle > 0.2:  # opening (or opening less): the wedge is as wide as it now is
            self.peak = angle
            self.jaw = angle
        else:
            self.closes += 1
            self.jaw = np.deg2rad(7.0) if self._caught() else angle
        self.clock.elapse(0.5)
        return CommandResult(True, sent=np.array([angle]))

    def wait(self, timeout_s=10.0):
        return True

    def hold(self):
        return CommandResult(True)


@pytest.fixture(scope="module")
def kinematics():
    return PsmKinematics()


def _scene(kinematics, shift):
    wire = np.array(load_bench_config().world.workspace_center_m, float)
    clock = Clock()
    arm = WireArm(kinematics, wire, shift, clock)
    # perception puts the wire 2 mm across and 1 mm along from where it is, 1.5 mm too high
    seen = wire + 0.002 * ACROSS + 0.001 * TANGENT + np.array([0.0, 0.0, 0.0015])
    return arm, clock, top_down_grasp(seen, TANGENT, LND_JAW.grip_depth_m), wire


def test_the_probing_finds_the_wire_where_the_encoders_see_it_and_how_that_moves_with_height(kinematics):
    def shift(h):  # the encoders see the jaws 1.2 mm across, 0.15 mm more per mm of height
        return 0.0012 + 0.15 * (h - 0.05)

    arm, clock, T_seen, wire = _scene(kinematics, shift)
    fix = find_wire(arm, kinematics, T_seen, TANGENT, clock)
    assert fix.found, fix.reason
    assert fix.probes == arm.closes and fix.probes <= WireProbeConfig().max_probes
    assert fix.seconds == pytest.approx(clock.now_s()) and fix.seconds > 0
    assert len(fix.sights) == 2 and abs(fix.sights[0].depth_m - fix.sights[1].depth_m) >= 0.003
    assert fix.slope == pytest.approx(0.15, abs=0.03)
    # a centimetre above the grasp, where the demonstrations are placed
    T_above = T_seen @ make_T(p=np.array([0.0, 0.0, -0.01]))
    h = float(T_above[2, 3])
    expected = float((wire - fix.origin) @ fix.across) + shift(h)
    assert fix.wire_u_m(h) == pytest.approx(expected, abs=2e-4)
    # jaws put over the wire by the fix are there as their encoders see it
    assert fix.across_offset_m(fix.over_wire(T_above)) == pytest.approx(0.0, abs=1e-9)


def test_the_probing_says_so_when_no_close_stops_on_a_wire(kinematics):
    arm, clock, T_seen, wire = _scene(kinematics, lambda h: 0.0)
    arm.wire = wire + 0.05 * ACROSS  # 5 cm away: no close finds it
    fix = find_wire(arm, kinematics, T_seen, TANGENT, clock)
    assert not fix.found and "no close stopped on the wire" in fix.reason and fix.probes > 0


def test_probe_settings_are_checked():
    with pytest.raises(ConfigError):
        WireProbeConfig(opening_rad=0.1)  # under the angle that lets go of a wire
    with pytest.raises(ConfigError):
        WireProbeConfig(depths_m=(0.02,))  # beyond the jaws
