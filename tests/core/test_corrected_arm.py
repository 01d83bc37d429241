"""A corrected arm on an arm whose joints sit off its encoders by exactly its correction: it
reports where the tool really is, and its commands (joints and poses, move and servo) put the
tool where they ask, from either side of the backlash; a joint asked to move less than its
backlash band stays where it is."""

from dataclasses import replace

import numpy as np
import pytest

from houston.core.corrected_arm import CorrectedArm
from houston.core.errors import ConfigError
from houston.core.interfaces import CommandResult, OperatingState
from houston.core.joint_correction import ArmCorrection, feature_count
from houston.core.psm import PsmKinematics
from houston.core.transforms import make_T, rot_z

KIN = PsmKinematics()
HOME = np.array([0.55, 0.0, 0.135, 0.0, 0.0, 0.0])
BASE = make_T(rot_z(0.4), np.array([0.1, -0.05, 0.2]))


def _truth(backlash: bool = True) -> ArmCorrection:
    rng = np.random.default_rng(0)
    W = rng.normal(scale=0.003, size=(feature_count(2), 6))
    W[:6] += np.diag([0.01, 0.04, 0.001, 0.05, 0.05, 0.05])
    W[-6:] = np.diag([0.0006, 0.004, 0.00008, 0.004, 0.004, 0.004]) if backlash else 0.0
    return ArmCorrection(2, HOME, np.full(6, 0.2), W, BASE, HOME[None, :], 100.0)


class CableArm:
    """A stand-in arm: the encoders go where commanded at once; the joints sit at the truth's
    offset from them, on the side of the backlash each joint last moved toward."""

    name = "PSM1"
    T_world_base = BASE

    def __init__(self, truth: ArmCorrection) -> None:
        self.truth = truth
        self.q = HOME.copy()
        self.moved = np.zeros(6)

    def true_pose(self) -> np.ndarray:
        return BASE @ KIN.forward(self.truth.true_joints(self.q, self.moved))

    def operating_state(self):
        return OperatingState.ENABLED

    def measured_jp(self):
        return self.q.copy()

    def setpoint_jp(self):
        return self.q.copy()

    def measured_cp(self):
        return BASE @ KIN.forward(self.q)

    def jaw_measured(self):
        return 0.0

    def _go(self, q):
        step = q - self.q
        self.moved = np.where(np.abs(step) > 1e-12, np.sign(step), self.moved)
        self.q = np.asarray(q, float).copy()
        return CommandResult(True, sent=self.q.copy())

    def move_jp(self, q):
        return self._go(q)

    servo_jp = move_jp

    def move_cp(self, T):
        return self._go(KIN.inverse(np.linalg.inv(BASE) @ T, self.q))

    servo_cp = move_cp


@pytest.mark.parametrize("command", ["move_cp", "servo_cp"])
def test_a_pose_command_puts_the_tool_where_it_asks(command):
    # No backlash: a small pose change moves some joints by less than a band (tested below).
    arm = CableArm(_truth(backlash=False))
    corrected = CorrectedArm(arm, _truth(backlash=False), KIN)
    plain = BASE @ KIN.forward(HOME + np.array([0.1, -0.05, 0.01, 0.2, 0.1, -0.1]))
    for sign in (1, -1, 1):
        wanted = make_T(p=np.array([0.004, -0.006, 0.002]) * sign) @ plain
        assert getattr(corrected, command)(wanted).accepted
        # Within the inverse kinematics' tolerance (1e-5 m, 1e-4 rad).
        np.testing.assert_allclose(arm.true_pose(), wanted, atol=1e-4)
        np.testing.assert_allclose(corrected.measured_cp(), wanted, atol=1e-4)
        assert np.linalg.norm(arm.true_pose()[:3, 3] - wanted[:3, 3]) < 2e-5


def test_a_joint_command_puts_the_joints_where_it_asks_from_either_side_of_the_backlash():
    truth = _truth()
    arm = CableArm(truth)
    corrected = CorrectedArm(arm, truth, KIN)
    step = np.array([0.05, 0.1, 0.01, -0.3, 0.2, 0.1])
    for wanted in (HOME + step, HOME - step, HOME + step):
        assert corrected.move_jp(wanted).accepted
        np.testing.assert_allclose(truth.true_joints(arm.q, arm.moved), wanted, atol=1e-9)
        np.testing.assert_allclose(corrected.measured_jp(), wanted, atol=1e-9)
    # The encoders were sent elsewhere: by the offset, centimetres at the jaws.
    assert np.linalg.norm(arm.q - wanted) > 0.03


def test_the_uncorrected_arm_misses_by_the_cable_error():
    arm = CableArm(_truth())
    wanted = BASE @ KIN.forward(HOME + np.array([0.1, -0.05, 0.01, 0.2, 0.1, -0.1]))
    arm.move_cp(wanted)
    assert np.linalg.norm(arm.true_pose()[:3, 3] - wanted[:3, 3]) > 0.002


def test_commands_that_are_not_finite_are_refused_and_nothing_is_sent():
    arm = CableArm(_truth())
    corrected = CorrectedArm(arm, _truth(), KIN)
    before = arm.q.copy()
    assert not corrected.move_jp(np.full(6, np.nan)).accepted
    assert not corrected.move_cp(np.full((4, 4), np.inf)).accepted
    np.testing.assert_array_equal(arm.q, before)


def test_a_correction_fitted_with_another_base_is_refused():
    truth = _truth()
    other = replace(truth, T_world_base=make_T(p=np.array([0.0, 0.0, 0.01])))
    with pytest.raises(ConfigError, match="another base"):
        CorrectedArm(CableArm(truth), other, KIN)


def test_a_joint_asked_to_move_within_its_backlash_band_stays_where_it_is():
    truth = _truth()
    arm = CableArm(truth)
    corrected = CorrectedArm(arm, truth, KIN)
    start = HOME + np.array([0.05, 0.1, 0.01, -0.3, 0.2, 0.1])
    corrected.move_jp(start)
    before = arm.q.copy()
    # Back by less than the wrist pitch's band (2 x 0.004 rad): either side would overshoot.
    wanted = corrected.measured_jp() - np.array([0.0, 0.0, 0.0, 0.0, 0.003, 0.0])
    assert corrected.move_jp(wanted).accepted
    assert arm.q[4] == before[4]
