"""The grasp correction: the beta-decay rule, convergence of the stepping loop, ensembles."""

import json

import numpy as np
import pytest
import torch

from houston.control.grasp_net import NETWORK_VERSION, Ensemble, GraspNet, SharedGraspNet, shipped_policy
from houston.control.grasp_policy import (
    GraspPolicyConfig,
    LearnedCorrection,
    SharedCorrection,
    across_wire,
    agreed_direction,
    decayed_steps,
)
from houston.core.errors import ConfigError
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


def test_stepping_with_beta_decay_converges_below_the_stop_threshold():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(0)
    arm = SimArm(world, "PSM2")
    target = world.T_world_tool_true("PSM2")[:3, 3] + np.array([0.0031, -0.0024, 0.0])
    policies = {("PSM2", a): Oracle(world, "PSM2", target, a) for a in "xy"}
    steps = []
    cameras = {n: SimCamera(world, n) for n in ("stereo_left", "overhead")}
    every_axis = GraspPolicyConfig(min_across_wire=0.0)
    record = lambda axis, i, s: steps.append((axis, s))  # noqa: E731
    LearnedCorrection(policies, cameras, every_axis, on_step=record).correct(arm)
    error = world.T_world_tool_true("PSM2")[:3, 3] - target
    assert np.all(np.abs(error[:2]) < 0.0005)
    assert {a for a, _ in steps} == {"x", "y"}
    assert min(abs(s) for _, s in steps) >= GraspPolicyConfig().min_step_m


def test_ensemble_round_trip_and_majority_vote(tmp_path):
    nets = [GraspNet(4) for _ in range(5)]
    ensemble = Ensemble(nets)
    crop = np.zeros((140, 200, 3), np.uint8)
    votes = ensemble.votes(crop)
    assert set(votes.tolist()) <= {-1, 1} and ensemble.direction(crop) == (1 if votes.sum() > 0 else -1)
    ensemble.save(tmp_path / "e.pt", {"note": "test"})
    again = Ensemble.load(tmp_path / "e.pt")
    np.testing.assert_array_equal(again.votes(crop), votes)
    stored = torch.load(tmp_path / "e.pt", weights_only=True)["members"][0]
    assert {v.dtype for v in stored.values() if v.is_floating_point()} == {torch.float16}
    for net, back in zip(nets, again.nets, strict=True):
        for (name, a), b in zip(net.state_dict().items(), back.state_dict().values(), strict=True):
            assert b.dtype == a.dtype, name  # loaded back at full precision
            torch.testing.assert_close(b.float(), a.float(), rtol=1e-3, atol=1e-3)
    assert json.loads((tmp_path / "e.json").read_text())["note"] == "test"


class SharedOracle:
    """A stand-in Shared (x,y) ensemble: both directions toward a target (from ground truth)."""

    def __init__(self, world, arm, target):
        self.world, self.arm, self.target = world, arm, target

    def votes(self, crop_x, crop_y):
        assert crop_x.shape[:2] == (140, 200) and crop_y.shape[:2] == (200, 70)
        return np.where(self.target[:2] > self.world.T_world_tool_true(self.arm)[:2, 3], 1, -1)[None, :]


def test_shared_stepping_moves_both_axes_at_once_and_converges():
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(0)
    arm = SimArm(world, "PSM1")
    target = world.T_world_tool_true("PSM1")[:3, 3] + np.array([-0.0027, 0.0035, 0.0])
    cameras = {n: SimCamera(world, n) for n in ("stereo_left", "overhead")}
    steps = []
    correction = SharedCorrection(
        {"PSM1": SharedOracle(world, "PSM1", target)}, cameras, GraspPolicyConfig(min_across_wire=0.0)
    )
    correction.on_step = lambda axis, i, s: steps.append((i, axis))
    correction.correct(arm)
    error = world.T_world_tool_true("PSM1")[:3, 3] - target
    assert np.all(np.abs(error[:2]) < 0.0005)
    assert (0, "x") in steps and (0, "y") in steps


def test_shared_ensemble_votes_on_both_crops_and_round_trips(tmp_path):
    ensemble = Ensemble([SharedGraspNet(4) for _ in range(3)])
    x, y = np.zeros((140, 200, 3), np.uint8), np.full((200, 70, 3), 90, np.uint8)
    votes = ensemble.votes(x, y)
    assert votes.shape == (3, 2) and ensemble.directions(x, y).shape == (2,)
    with pytest.raises(ConfigError, match="takes 2 crop"):
        ensemble.votes(x)
    ensemble.save(tmp_path / "s.pt", {})
    again = Ensemble.load(tmp_path / "s.pt")
    assert again.kind == "shared"
    np.testing.assert_array_equal(again.votes(x, y), votes)


def test_a_file_that_is_no_ensemble_is_refused(tmp_path):
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="cannot load grasp policy"):
        Ensemble.load(tmp_path / "bad.pt")


@pytest.mark.parametrize("arm", ["PSM1", "PSM2"])
@pytest.mark.parametrize("axis", ["x", "y", "xy"])
def test_shipped_policies_load_with_their_manifests(arm, axis):
    path = shipped_policy(arm, axis)
    assert len(Ensemble.load(path).nets) == 5
    manifest = json.loads(path.with_suffix(".json").read_text())
    assert manifest["command"].startswith("houston train grasp")
    assert manifest["val_accuracy"] > 0.6


def test_an_ensemble_from_the_older_network_is_refused_with_a_reason(tmp_path):
    import torch

    torch.save({"members": [{}], "width": 16, "pool": 2, "kind": "axis"}, tmp_path / "old.pt")
    with pytest.raises(ConfigError, match=r"older grasp network \(version none, this is \d+\); retrain it"):
        Ensemble.load(tmp_path / "old.pt")
    Ensemble([GraspNet(4, (140, 200))]).save(tmp_path / "new.pt", {})
    state = torch.load(tmp_path / "new.pt", weights_only=True)
    assert state["version"] == NETWORK_VERSION and len(Ensemble.load(tmp_path / "new.pt").nets) == 1
    torch.save(dict(state, version=NETWORK_VERSION - 1), tmp_path / "v2.pt")
    with pytest.raises(ConfigError, match=f"version {NETWORK_VERSION - 1}, this is {NETWORK_VERSION}"):
        Ensemble.load(tmp_path / "v2.pt")


def test_networks_keep_where_things_are_in_the_crop():
    """No global pooling: the same blob left or right of the centre gives different features."""
    import torch

    net = GraspNet(4, (140, 200)).eval()
    left, right = torch.zeros(1, 3, 140, 200), torch.zeros(1, 3, 140, 200)
    left[..., 60:80, 40:60], right[..., 60:80, 140:160] = 1.0, 1.0
    with torch.no_grad():
        assert not torch.allclose(net.features(left), net.features(right))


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
    world = SimWorld(options=SimOptions(cable=CableErrorConfig().scaled(0.0)))
    world.reset(0)
    arm = SimArm(world, "PSM2")
    wire = arm.measured_cp()[:3, 0]
    start = world.T_world_tool_true("PSM2")[:3, 3]
    target = start + np.array([0.003, 0.003, 0.0])
    policies = {("PSM2", a): Oracle(world, "PSM2", target, a) for a in "xy"}
    cameras = {n: SimCamera(world, n) for n in ("stereo_left", "overhead")}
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
