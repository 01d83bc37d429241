"""Command checks: non-finite, out-of-limit and too-large-step commands are refused."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from houston.core.errors import CommandRejected
from houston.core.safety import (
    CommandLimits,
    check_in_workspace,
    check_jaw_command,
    check_joint_command,
    check_pose_command,
)

LIMITS = CommandLimits()
HOME = np.array([0.5, 0.0, 0.13, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_joint_command_is_refused(bad):
    q = HOME.copy()
    q[4] = bad
    with pytest.raises(CommandRejected, match="not finite in outer_wrist_pitch"):
        check_joint_command(q, HOME, LIMITS, servo=False)


def test_out_of_limits_is_refused_and_slightly_out_is_clipped():
    q = HOME.copy()
    q[2] = 0.3
    with pytest.raises(CommandRejected, match=r"outer_insertion = 0\.3000 is outside"):
        check_joint_command(q, HOME, LIMITS, servo=False)
    q[2] = 0.24 + 5e-5
    assert check_joint_command(q, HOME, LIMITS, servo=False)[2] == 0.24


def test_servo_step_bound():
    q = HOME.copy()
    q[0] += 0.2
    assert check_joint_command(q, HOME, LIMITS, servo=False)[0] == pytest.approx(0.7)
    with pytest.raises(CommandRejected, match="outer_yaw would jump"):
        check_joint_command(q, HOME, LIMITS, servo=True)


@pytest.mark.parametrize("bad", [np.zeros(5), "abc", None, [[1, 2], [3, 4]]])
def test_malformed_joint_command_is_refused(bad):
    with pytest.raises(CommandRejected):
        check_joint_command(bad, HOME, LIMITS, servo=False)


@pytest.mark.slow
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6))
def test_accepted_commands_are_always_within_limits(values):
    try:
        q = check_joint_command(np.array(values), HOME, LIMITS, servo=True)
    except CommandRejected:
        return
    assert np.all(q >= LIMITS.lower) and np.all(q <= LIMITS.upper)
    assert np.all(np.abs(q - HOME) <= LIMITS.servo_step_max + 1e-12)


def test_pose_checks():
    check_pose_command(np.eye(4))
    T = np.eye(4)
    T[0, 0] = 2.0
    with pytest.raises(CommandRejected, match="proper rotation"):
        check_pose_command(T)
    T = np.eye(4)
    T[1, 3] = np.nan
    with pytest.raises(CommandRejected, match="not finite"):
        check_pose_command(T)
    with pytest.raises(CommandRejected, match="4x4"):
        check_pose_command(np.eye(3))
    mirror = np.diag([1.0, 1.0, -1.0, 1.0])
    with pytest.raises(CommandRejected):
        check_pose_command(mirror)


def test_jaw_checks():
    assert check_jaw_command(0.5, LIMITS) == 0.5
    for bad in (np.nan, 3.0, "x"):
        with pytest.raises(CommandRejected):
            check_jaw_command(bad, LIMITS)


def test_workspace_box():
    lo, hi = np.array([-0.1, -0.1, 0.0]), np.array([0.1, 0.1, 0.2])
    check_in_workspace(np.array([0.0, 0.05, 0.1]), lo, hi)
    with pytest.raises(CommandRejected, match="outside the workspace"):
        check_in_workspace(np.array([0.0, 0.05, -0.01]), lo, hi)


class RecordingArm:
    """An arm that executes whatever reaches it and remembers it."""

    name = "PSM9"

    def __init__(self) -> None:
        from houston.core.transforms import make_T

        self.T_world_base = make_T(p=np.array([0.0, 0.0, -0.3]))
        self.q = HOME.copy()
        self.sent: list[tuple[str, object]] = []

    def setpoint_jp(self) -> np.ndarray:
        return self.q.copy()

    def _take(self, command: str, value: object):
        from houston.core.interfaces import CommandResult

        self.sent.append((command, value))
        return CommandResult(True, sent=np.asarray(value))

    def servo_jp(self, q):
        return self._take("servo_jp", q)

    def move_jp(self, q):
        return self._take("move_jp", q)

    def servo_cp(self, T):
        return self._take("servo_cp", T)

    def move_cp(self, T):
        return self._take("move_cp", T)

    def jaw_move(self, angle):
        return self._take("jaw_move", angle)


@pytest.fixture
def safe():
    from houston.core.psm import PsmKinematics
    from houston.core.safety import SafeArm, Workspace

    inner = RecordingArm()
    box = Workspace(np.array([-0.15, -0.15, -1.0]), np.array([0.15, 0.15, 1.0]))
    return SafeArm(inner, PsmKinematics(), box, LIMITS), inner


@pytest.mark.parametrize(
    "command, value",
    [
        ("move_jp", np.full(6, np.nan)),
        ("move_jp", np.array([0, 0, 0.5, 0, 0, 0])),
        ("servo_jp", HOME + np.array([0.4, 0, 0, 0, 0, 0])),
        ("move_cp", np.eye(4) * 2),
        ("move_cp", np.array([[1, 0, 0, 0.5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])),
        ("jaw_move", 9.0),
    ],
)
def test_a_refused_command_never_reaches_the_arm(safe, command, value):
    arm, inner = safe
    result = getattr(arm, command)(value)
    assert not result.accepted and result.reason
    assert inner.sent == [] and arm.rejected[command] == 1


def test_an_accepted_command_reaches_the_arm_clipped_into_the_limits(safe):
    arm, inner = safe
    q = HOME.copy()
    q[1] = LIMITS.upper[1] + 0.5 * LIMITS.clip_tolerance[1]
    assert arm.move_jp(q).accepted
    ((command, sent),) = inner.sent
    assert command == "move_jp" and sent[1] == LIMITS.upper[1]
    assert arm.jaw_move(LIMITS.jaw_upper_rad + 5e-4).accepted
    assert inner.sent[-1] == ("jaw_move", LIMITS.jaw_upper_rad)


def test_every_arm_the_system_makes_is_behind_the_safety_layer():
    from houston.core.bench import load_bench_config
    from houston.core.safety import SafeArm
    from houston.server.bus.arm import bus_arm
    from houston.sim.arm import sim_arms
    from houston.sim.world import SimWorld

    world = SimWorld()
    try:
        assert all(isinstance(arm, SafeArm) for arm in sim_arms(world).values())
    finally:
        world.close()

    class NoConnection:
        def subscribe(self, key: str) -> None:
            pass

    arm = bus_arm(NoConnection(), "PSM1", load_bench_config())  # type: ignore[arg-type]  # a stand-in that only subscribes
    assert isinstance(arm, SafeArm)
