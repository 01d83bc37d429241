"""The grasp correction: the beta-decay rule, convergence of the stepping loop, ensembles."""

import numpy as np
import pytest

from houston.control.grasp_policy import (
    GraspPolicyConfig,
    LearnedCorrection,
    SharedCorrection,
    across_wire,
    agreed_direction,
    decayed_steps,
)
from houston.sim.arm import SimArm
from houston.sim.cable_error import CableErrorConfig
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimOptions, SimWorld


def test_step_halves_whenever_the_vote_flips():
    cfg = GraspPolicyConfig(initial_step_m=0.002, beta=0.5, min_step_m=0.0002)
    steps = decayed_steps([1, 1, -1, 1, 1, -1], cfg)
    assert steps == pytest.approx([0.002, 0.002, 0.001, 0.0005, 0.0005, 0.00025])


def test_a_policy_that_keeps_voting_one_way_stops_at_the_correction_bound():
    cfg = GraspPolicyConfig(max_correction_m=0.005)
    steps = decayed_steps([1] * 10, cfg)
    assert sum(steps) <= 0.005 + 1e-12 and steps[-1] == 0.0


class Oracle:
    """A stand-in ensemble that votes toward a target along one axis (from ground truth)."""

    def __init__(self, world, arm, target, axis):
        self.world, self.arm, self.target, self.k = world, arm, target, "xy".index(axis)

    def votes(self, crop):
        here = self.world.T_world_tool_true(self.arm)[self.k, 3]
        return np.array([1 if self.target[self.k] > here else -1])


def _bench(arm="PSM2"):
    """A world without cable error at configuration 0, its receiving `arm` and the crops'
    cameras."""
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(0)
    return world, SimArm(world, arm), {n: SimCamera(world, n) for n in ("stereo_left", "overhead")}


def _oracles(world, target):
    return {("PSM2", a): Oracle(world, "PSM2", target, a) for a in "xy"}


def test_stepping_with_beta_decay_converges_below_the_stop_threshold():
    world, arm, cameras = _bench()
    target = world.T_world_tool_true("PSM2")[:3, 3] + np.array([0.0031, -0.0024, 0.0])
    policies = _oracles(world, target)
    steps = []
    every_axis = GraspPolicyConfig(min_across_wire=0.0)
    record = lambda axis, i, s: steps.append((axis, s))  # noqa: E731
    LearnedCorrection(policies, cameras, every_axis, on_step=record).correct(arm)
    error = world.T_world_tool_true("PSM2")[:3, 3] - target
    assert np.all(np.abs(error[:2]) < 0.0005)
    assert {a for a, _ in steps} == {"x", "y"}
    assert min(abs(s) for _, s in steps) >= GraspPolicyConfig().min_step_m


class SharedOracle:
    """A stand-in Shared (x,y) ensemble: both directions toward a target (from ground truth)."""

    def __init__(self, world, arm, target):
        self.world, self.arm, self.target = world, arm, target

    def votes(self, crop_x, crop_y):
        assert crop_x.shape[:2] == (140, 200) and crop_y.shape[:2] == (200, 70)
        return np.where(self.target[:2] > self.world.T_world_tool_true(self.arm)[:2, 3], 1, -1)[None, :]


def test_shared_stepping_moves_both_axes_at_once_and_converges():
    world, arm, cameras = _bench("PSM1")
    target = world.T_world_tool_true("PSM1")[:3, 3] + np.array([-0.0027, 0.0035, 0.0])
    steps = []
    correction = SharedCorrection(
        {"PSM1": SharedOracle(world, "PSM1", target)}, cameras, GraspPolicyConfig(min_across_wire=0.0)
    )
    correction.on_step = lambda axis, i, s: steps.append((i, axis))
    correction.correct(arm)
    error = world.T_world_tool_true("PSM1")[:3, 3] - target
    assert np.all(np.abs(error[:2]) < 0.0005)
    assert (0, "x") in steps and (0, "y") in steps


def test_an_unsure_ensemble_moves_nothing_and_halves_the_step():
    assert agreed_direction(np.array([1, 1, 1, 1, 1]), 1.0) == 1
    assert agreed_direction(np.array([-1, -1, -1, -1, -1]), 1.0) == -1
    assert agreed_direction(np.array([1, 1, 1, 1, -1]), 1.0) == 0
    assert agreed_direction(np.array([1, 1, 1, 1, -1]), 0.8) == 1
    assert agreed_direction(np.array([1, -1]), 0.6) == 0
    cfg = GraspPolicyConfig(initial_step_m=0.002, beta=0.5, min_step_m=0.0002)
    assert decayed_steps([1, 0, 1, 0, 0, 0, 1], cfg) == pytest.approx([0.002, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0])


def test_an_axis_along_the_wire_is_not_corrected():
    assert across_wire("x", np.array([1.0, 0.0, 0.0])) == pytest.approx(0.0)
    assert across_wire("y", np.array([1.0, 0.0, 0.3])) == pytest.approx(1.0)
    assert across_wire("x", np.array([1.0, 1.0, 0.0])) == pytest.approx(np.sqrt(0.5))
    world, arm, cameras = _bench()
    wire = arm.measured_cp()[:3, 0]
    start = world.T_world_tool_true("PSM2")[:3, 3]
    target = start + np.array([0.003, 0.003, 0.0])
    policies = _oracles(world, target)
    across = {a: across_wire(a, wire) for a in "xy"}
    assert abs(across["x"] - across["y"]) > 0.1  # the jaws are not at 45 degrees here
    threshold = (across["x"] + across["y"]) / 2  # one axis passes, the other does not
    cfg = GraspPolicyConfig(min_across_wire=threshold)
    moved = {a for a in "xy" if across[a] >= threshold}
    steps = []
    LearnedCorrection(policies, cameras, cfg, on_step=lambda axis, i, s: steps.append(axis)).correct(arm)
    assert {a for a in steps} == moved
    error = world.T_world_tool_true("PSM2")[:3, 3] - target
    for k, a in enumerate("xy"):
        assert (abs(error[k]) < 0.0005) == (a in moved)


class Unsure:
    """A stand-in ensemble whose members never agree."""

    def votes(self, crop):
        return np.array([1, -1, 1, -1])


def test_an_unsure_vote_is_reported_as_a_step_of_zero_and_moves_nothing():
    world, arm, cameras = _bench()
    start = world.T_world_tool_true("PSM2")[:3, 3].copy()
    cfg = GraspPolicyConfig(min_across_wire=0.0)
    steps = []
    policies = {("PSM2", a): Unsure() for a in "xy"}
    LearnedCorrection(policies, cameras, cfg, on_step=lambda axis, i, s: steps.append((axis, s))).correct(arm)
    assert steps and all(s == 0.0 for _, s in steps) and {a for a, _ in steps} == {"x", "y"}
    assert np.allclose(world.T_world_tool_true("PSM2")[:3, 3], start, atol=1e-6)


def test_refine_corrects_only_its_axes_from_its_smaller_first_step():
    world, arm, cameras = _bench()
    target = world.T_world_tool_true("PSM2")[:3, 3] + np.array([0.0015, -0.0012, 0.0])
    policies = _oracles(world, target)
    cfg = GraspPolicyConfig(min_across_wire=0.0, refine_axes=("y",), refine_initial_step_m=0.001)
    steps = []
    LearnedCorrection(policies, cameras, cfg, on_step=lambda axis, i, s: steps.append((axis, s))).refine(arm)
    assert {a for a, _ in steps} == {"y"} and abs(steps[0][1]) == pytest.approx(0.001)
    error = world.T_world_tool_true("PSM2")[:3, 3] - target
    assert abs(error[1]) < 0.0005 and abs(error[0]) == pytest.approx(0.0015, abs=1e-4)
    none = GraspPolicyConfig(min_across_wire=0.0, refine_axes=())
    target += np.array([0.0, 0.002, 0.0])  # off the wire again, but refine has no axis to correct
    before = len(steps)
    LearnedCorrection(policies, cameras, none, on_step=lambda axis, i, s: steps.append((axis, s))).refine(arm)
    assert len(steps) == before


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"refine_axes": ("z",)}, "refine_axes"), ({"refine_initial_step_m": 0.003}, "refine_initial_step_m")],
)
def test_the_refine_settings_are_checked(kwargs, match):
    from houston.core.errors import ConfigError

    with pytest.raises(ConfigError, match=match):
        GraspPolicyConfig(**kwargs)
