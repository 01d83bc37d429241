"""The ONNX export of the segmentation network: the shipped exports compute what torch does
from the checkpoint beside them, and an export keeps H, W and the batch dynamic."""

import json

import numpy as np
import onnx
import pytest
import torch

from houston.perception.onnx_export import OPSET, export_segmentation
from houston.perception.onnx_session import manifest_path, sha256_file
from houston.perception.segnet import (
    DEFAULT_WEIGHTS,
    DETECTOR_WEIGHTS,
    NO_SIM_WEIGHTS,
    Segmenter,
    shipped_weights,
)
from houston.perception.segnet_torch import (
    ARCHITECTURES,
    SegmentationNet,
    checkpoint_state,
    load_segnet,
    make_segnet,
    to_tensor,
)
from houston.sim.datagen import in_gripper_sample
from houston.sim.datagen_config import DatagenConfig
from houston.sim.world import SimWorld

TOLERANCE = 1e-4


@pytest.fixture(scope="module")
def images():
    """A rendered stereo window pair (256 x 192) and a whole left frame (1280 x 720)."""
    world = SimWorld()
    left, right, mask_l, _, _ = in_gripper_sample(
        world, np.random.default_rng(7), DatagenConfig(window_width=256, window_height=192)
    )
    world.reset(3)
    frame = world.render("stereo_left").rgb
    world.close()
    assert mask_l.any() and frame.shape == (720, 1280, 3)
    return {"window_left": left, "window_right": right, "frame": frame}


def _torch_probability(net: SegmentationNet, rgb: np.ndarray) -> np.ndarray:
    with torch.inference_mode():
        return torch.sigmoid(net(to_tensor(rgb)))[0, 0].numpy()


@pytest.mark.slow
@pytest.mark.parametrize("name", [DEFAULT_WEIGHTS, NO_SIM_WEIGHTS, DETECTOR_WEIGHTS])
def test_the_shipped_export_is_the_checkpoint_beside_it(name, images):
    pt = shipped_weights(name)
    manifest = json.loads(manifest_path(pt.with_suffix(".onnx")).read_text())
    assert manifest["source_sha256"] == sha256_file(pt), f"{pt.with_suffix('.onnx')} is stale: re-export"
    net, segment = load_segnet(pt), Segmenter(pt)
    for what, rgb in images.items():
        expected = _torch_probability(net, rgb)
        (got,) = segment.probabilities(rgb)
        diff = float(np.max(np.abs(got - expected)))
        assert diff <= TOLERANCE, f"{name} on the {what}: max |onnx - torch| {diff:.2g}"
        np.testing.assert_array_equal(segment(rgb), expected > 0.5)
    pair = segment.probabilities(images["window_left"], images["window_right"])
    assert float(np.max(np.abs(pair[1] - _torch_probability(net, images["window_right"])))) <= TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("arch", sorted(ARCHITECTURES))
def test_an_export_keeps_height_width_and_batch_dynamic_and_says_what_it_came_from(tmp_path, arch):
    torch.manual_seed(0)
    net = make_segnet(arch, 4).eval()
    with torch.no_grad():  # batch norm statistics that are not the identity
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.running_mean.uniform_(-0.2, 0.2)
                m.running_var.uniform_(0.5, 1.5)
    torch.save(checkpoint_state(net), tmp_path / "w.pt")
    out = export_segmentation(tmp_path / "w.pt")
    assert out == tmp_path / "w.onnx"
    segment = Segmenter(tmp_path / "w.pt")
    rng = np.random.default_rng(0)
    for h, w in ((48, 64), (96, 32), (720, 1280)):
        rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        expected = _torch_probability(net, rgb)
        assert float(np.max(np.abs(segment.probabilities(rgb)[0] - expected))) <= TOLERANCE
    batch = [rng.integers(0, 256, (52, 60, 3), dtype=np.uint8) for _ in range(3)]
    for got, rgb in zip(segment.probabilities(*batch), batch, strict=True):
        assert float(np.max(np.abs(got - _torch_probability(net, rgb)))) <= TOLERANCE
    manifest = json.loads((tmp_path / "w.onnx.json").read_text())
    assert manifest["source"] == "w.pt" and manifest["source_sha256"] == sha256_file(tmp_path / "w.pt")
    assert manifest["opset"] == OPSET >= 17 and manifest["kind"] == "segmentation"
    assert manifest["torch"] == torch.__version__ and manifest["onnx"] == onnx.__version__
    assert list(manifest["inputs"]) == ["rgb"] and list(manifest["outputs"]) == ["probability"]
    assert [isinstance(d, str) for d in manifest["inputs"]["rgb"]] == [True, True, True, False]  # B, H, W, 3
    assert onnx.load(str(out)).graph.input[0].type.tensor_type.elem_type == onnx.TensorProto.UINT8
    assert onnx.load(str(out)).opset_import[0].version == OPSET
