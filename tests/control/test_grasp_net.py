"""The runtime grasp ensembles (ONNX Runtime): the shipped ones, majority votes, refusals."""

import json
import shutil

import numpy as np
import onnx
import pytest

from houston.control.grasp_net import (
    NETWORK_VERSION,
    VERSION_KEY,
    Ensemble,
    load_shipped,
    majority,
    shipped_policy,
)
from houston.core.errors import ConfigError
from houston.perception.segnet import shipped_weights


@pytest.mark.parametrize("arm", ["PSM1", "PSM2"])
@pytest.mark.parametrize("axis", ["x", "y", "xy"])
def test_shipped_policies_load_with_their_manifests(arm, axis):
    path = shipped_policy(arm, axis)
    ensemble = load_shipped(arm, axis)
    assert ensemble.members == 5 and ensemble.crops == (2 if axis == "xy" else 1)
    assert ensemble.kind == ("shared" if axis == "xy" else "axis")
    manifest = json.loads(path.with_suffix(".json").read_text())
    assert manifest["command"].startswith("houston train grasp")
    assert manifest["val_accuracy"] > 0.6


def test_the_majority_of_each_output_wins_and_a_tie_is_minus():
    votes = np.array([[1, -1], [1, -1], [-1, 1], [1, 1]])
    np.testing.assert_array_equal(majority(votes), [1, -1])
    np.testing.assert_array_equal(majority(np.array([[1], [-1]])), [-1])


def test_votes_are_signs_of_each_members_logits():
    ensemble = Ensemble.load(shipped_policy("PSM2", "xy"))
    x, y = np.full((140, 200, 3), 120, np.uint8), np.full((200, 70, 3), 60, np.uint8)
    logits = ensemble.logits(x, y)
    assert logits.shape == (5, 2)
    np.testing.assert_array_equal(ensemble.votes(x, y), np.where(logits > 0, 1, -1))
    np.testing.assert_array_equal(ensemble.directions(x, y), majority(np.where(logits > 0, 1, -1)))


def test_an_export_of_another_network_version_and_a_missing_one_are_refused(tmp_path):
    model = onnx.load(str(shipped_policy("PSM1", "x").with_suffix(".onnx")))
    for prop in model.metadata_props:
        if prop.key == VERSION_KEY:
            prop.value = str(NETWORK_VERSION - 1)
    onnx.save(model, str(tmp_path / "old.onnx"))
    with pytest.raises(ConfigError, match=f"version {NETWORK_VERSION - 1}, this is {NETWORK_VERSION}"):
        Ensemble.load(tmp_path / "old.onnx")
    shutil.copy(shipped_policy("PSM1", "x"), tmp_path / "alone.pt")
    with pytest.raises(ConfigError, match=r"cannot load grasp policy .*no alone\.onnx beside it"):
        Ensemble.load(tmp_path / "alone.pt")
    with pytest.raises(ConfigError, match="is not a HOUSTON grasp policy model"):
        Ensemble.load(shipped_weights().with_suffix(".onnx"))
