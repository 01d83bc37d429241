"""The grasp networks and ensembles in torch (training and export): round trips, votes, refusals."""

import json

import numpy as np
import pytest
import torch

from houston.control.grasp_net import NETWORK_VERSION
from houston.control.grasp_net_torch import GraspNet, SharedGraspNet, TorchEnsemble
from houston.core.errors import ConfigError


@pytest.mark.slow
def test_ensemble_round_trip_and_majority_vote(tmp_path):
    nets = [GraspNet(4) for _ in range(5)]
    ensemble = TorchEnsemble(nets)
    crop = np.zeros((140, 200, 3), np.uint8)
    votes = ensemble.votes(crop)
    assert set(votes.tolist()) <= {-1, 1} and ensemble.direction(crop) == (1 if votes.sum() > 0 else -1)
    ensemble.save(tmp_path / "e.pt", {"note": "test"})
    again = TorchEnsemble.load(tmp_path / "e.pt")
    np.testing.assert_array_equal(again.votes(crop), votes)
    stored = torch.load(tmp_path / "e.pt", weights_only=True)["members"][0]
    assert {v.dtype for v in stored.values() if v.is_floating_point()} == {torch.float16}
    for net, back in zip(nets, again.nets, strict=True):
        for (name, a), b in zip(net.state_dict().items(), back.state_dict().values(), strict=True):
            assert b.dtype == a.dtype, name  # loaded back at full precision
            torch.testing.assert_close(b.float(), a.float(), rtol=1e-3, atol=1e-3)
    assert json.loads((tmp_path / "e.json").read_text())["note"] == "test"


def test_shared_ensemble_votes_on_both_crops_and_round_trips(tmp_path):
    ensemble = TorchEnsemble([SharedGraspNet(4) for _ in range(3)])
    x, y = np.zeros((140, 200, 3), np.uint8), np.full((200, 70, 3), 90, np.uint8)
    votes = ensemble.votes(x, y)
    assert votes.shape == (3, 2) and ensemble.directions(x, y).shape == (2,)
    with pytest.raises(ConfigError, match="takes 2 crop"):
        ensemble.votes(x)
    ensemble.save(tmp_path / "s.pt", {})
    again = TorchEnsemble.load(tmp_path / "s.pt")
    assert again.kind == "shared"
    np.testing.assert_array_equal(again.votes(x, y), votes)


def test_a_file_that_is_no_ensemble_is_refused(tmp_path):
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ConfigError, match="cannot load grasp policy"):
        TorchEnsemble.load(tmp_path / "bad.pt")


def test_an_ensemble_from_the_older_network_is_refused_with_a_reason(tmp_path):
    torch.save({"members": [{}], "width": 16, "pool": 2, "kind": "axis"}, tmp_path / "old.pt")
    with pytest.raises(ConfigError, match=r"older grasp network \(version none, this is \d+\); retrain it"):
        TorchEnsemble.load(tmp_path / "old.pt")
    TorchEnsemble([GraspNet(4, (140, 200))]).save(tmp_path / "new.pt", {})
    state = torch.load(tmp_path / "new.pt", weights_only=True)
    assert state["version"] == NETWORK_VERSION and len(TorchEnsemble.load(tmp_path / "new.pt").nets) == 1
    torch.save(dict(state, version=NETWORK_VERSION - 1), tmp_path / "v2.pt")
    with pytest.raises(ConfigError, match=f"version {NETWORK_VERSION - 1}, this is {NETWORK_VERSION}"):
        TorchEnsemble.load(tmp_path / "v2.pt")


def test_networks_keep_where_things_are_in_the_crop():
    """No global pooling: the same blob left or right of the centre gives different features."""
    net = GraspNet(4, (140, 200)).eval()
    left, right = torch.zeros(1, 3, 140, 200), torch.zeros(1, 3, 140, 200)
    left[..., 60:80, 40:60], right[..., 60:80, 140:160] = 1.0, 1.0
    with torch.no_grad():
        assert not torch.allclose(net.features(left), net.features(right))
