"""The ONNX export of the grasp ensembles: the shipped exports vote as torch does from the
checkpoint beside them, and the separable pooling the export uses is adaptive max pooling."""

import json

import numpy as np
import pytest
import torch
from torch import nn

from houston.control.crops import CROPS, ego_crop
from houston.control.grasp_export import SeparableAdaptiveMaxPool2d, export_checkpoint, export_ensemble
from houston.control.grasp_net import Ensemble, shipped_policy
from houston.control.grasp_net_torch import GraspNet, SharedGraspNet, TorchEnsemble, crop_tensor
from houston.core.bench import other_arm
from houston.core.errors import ConfigError
from houston.perception.onnx_session import manifest_path, sha256_file
from houston.sim.arm import SimArm
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld

TOLERANCE = 1e-4


@pytest.mark.parametrize(("in_hw", "out_hw"), [((17, 25), (8, 12)), ((25, 8), (12, 4)), ((7, 5), (7, 5))])
def test_separable_pooling_is_adaptive_max_pooling_exactly(in_hw, out_hw):
    x = torch.randn(3, 4, *in_hw, generator=torch.Generator().manual_seed(1))
    assert torch.equal(SeparableAdaptiveMaxPool2d(in_hw, out_hw)(x), nn.AdaptiveMaxPool2d(out_hw)(x))


@pytest.fixture(scope="module")
def crops():
    """Real crops (x: inclined camera, y: overhead) around each receiver's jaws, per arm."""
    world = SimWorld()
    out: dict[str, list[dict[str, np.ndarray]]] = {"PSM1": [], "PSM2": []}
    for config in (0, 9, 20):
        for giver in ("PSM1", "PSM2"):
            world.reset(config, giver=giver)
            receiver = SimArm(world, other_arm(giver))
            out[other_arm(giver)].append(
                {a: ego_crop(SimCamera(world, CROPS[a].camera), receiver, CROPS[a]) for a in "xy"}
            )
    world.close()
    return out


def _torch_logits(ensemble: TorchEnsemble, *crops: np.ndarray) -> np.ndarray:
    x = [crop_tensor([c]) for c in crops]
    with torch.inference_mode():
        return np.stack([net(*x)[0].numpy() for net in ensemble.nets])


@pytest.mark.slow
@pytest.mark.parametrize("arm", ["PSM1", "PSM2"])
@pytest.mark.parametrize("axis", ["x", "y", "xy"])
def test_the_shipped_export_votes_as_the_checkpoint_beside_it(arm, axis, crops):
    pt = shipped_policy(arm, axis)
    manifest = json.loads(manifest_path(pt.with_suffix(".onnx")).read_text())
    assert manifest["source_sha256"] == sha256_file(pt), f"{pt.with_suffix('.onnx')} is stale: re-export"
    reference, runtime = TorchEnsemble.load(pt), Ensemble.load(pt)
    assert runtime.members == len(reference.nets) == 5 and runtime.kind == reference.kind
    for sample in crops[arm]:
        inputs = [sample["x"], sample["y"]] if axis == "xy" else [sample[axis]]
        expected = _torch_logits(reference, *inputs)
        got = runtime.logits(*inputs)
        assert got.shape == expected.shape
        assert float(np.max(np.abs(got - expected))) <= TOLERANCE
        np.testing.assert_array_equal(runtime.votes(*inputs), reference.votes(*inputs))
        np.testing.assert_array_equal(runtime.directions(*inputs), reference.directions(*inputs))


def test_a_runtime_ensemble_refuses_the_wrong_crops():
    ensemble = Ensemble.load(shipped_policy("PSM1", "x"))
    with pytest.raises(ConfigError, match="takes 1 crop"):
        ensemble.votes(np.zeros((140, 200, 3), np.uint8), np.zeros((200, 70, 3), np.uint8))
    with pytest.raises(ConfigError, match="takes 140x200 crops"):
        ensemble.votes(np.zeros((200, 70, 3), np.uint8))


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["axis", "shared"])
def test_an_exported_ensemble_votes_as_torch_at_any_batch(kind, tmp_path):
    torch.manual_seed(0)
    nets = (
        [GraspNet(4, (140, 200)) for _ in range(3)]
        if kind == "axis"
        else [SharedGraspNet(4) for _ in range(2)]
    )
    TorchEnsemble(nets).save(tmp_path / "e.pt", {})
    export_ensemble(tmp_path / "e.pt")
    reference, runtime = TorchEnsemble.load(tmp_path / "e.pt"), Ensemble.load(tmp_path / "e.pt")
    assert runtime.kind == kind and runtime.members == len(nets)
    rng = np.random.default_rng(0)
    shapes = [(140, 200, 3)] if kind == "axis" else [(140, 200, 3), (200, 70, 3)]
    for _ in range(3):
        inputs = [rng.integers(0, 256, s, dtype=np.uint8) for s in shapes]
        assert float(np.max(np.abs(runtime.logits(*inputs) - _torch_logits(reference, *inputs)))) <= TOLERANCE
    batch = {
        name: np.random.default_rng(1).random((4, 3, *s[:2]), dtype=np.float32)
        for name, s in zip(runtime.input_names, shapes, strict=True)
    }
    (logits,) = runtime.session.run(["logits"], batch)
    assert logits.shape == (4, len(nets), 1 if kind == "axis" else 2)
    manifest = json.loads((tmp_path / "e.onnx.json").read_text())
    assert manifest["float16_stored_weights"] >= len(nets)  # the float16 checkpoint's big weights
    assert manifest["metadata"]["houston_network_version"] == "3"


def test_export_refuses_a_file_that_is_no_checkpoint_of_ours(tmp_path):
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match="not a checkpoint"):
        export_checkpoint(tmp_path / "junk.pt")
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(ConfigError, match="neither segmentation weights nor a grasp-policy ensemble"):
        export_checkpoint(tmp_path / "other.pt")
