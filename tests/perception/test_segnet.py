"""The segmentation network and the shipped weights, checked on freshly rendered images."""

import numpy as np
import pytest
import torch

from houston.core.errors import ConfigError
from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, SegNet, WeightsInfo, shipped_weights
from houston.sim.datagen import DatagenConfig, in_gripper_sample
from houston.sim.world import SimWorld


def test_network_is_fully_convolutional():
    net = SegNet(8).eval()
    with torch.inference_mode():
        assert net(torch.rand(1, 3, 48, 64)).shape == (1, 1, 48, 64)
        assert net(torch.rand(2, 3, 96, 32)).shape == (2, 1, 96, 32)
    assert sum(p.numel() for p in net.parameters()) < 100_000


def test_shipped_weights_have_a_manifest_saying_how_they_were_made():
    for name in ("segnet.pt", NO_SIM_WEIGHTS):
        info = WeightsInfo.read(shipped_weights(name))
        assert info.path.stat().st_size < 1_000_000
        assert info.manifest["command"].startswith("houston train segmentation")
        assert info.manifest["in_gripper_train"] >= 100
        assert 0 < info.manifest["iou_in_gripper_val"] <= 1
    assert WeightsInfo.read(shipped_weights(NO_SIM_WEIGHTS)).manifest["floating_train"] == 0


@pytest.fixture(scope="module")
def fresh():
    world = SimWorld()
    cfg = DatagenConfig(window_width=256, window_height=192)
    out = [in_gripper_sample(world, np.random.default_rng([2027, i]), cfg) for i in range(10)]
    world.close()
    return out


def test_shipped_weights_segment_fresh_bench_renders(fresh):
    segment = Segmenter()
    inter = union = 0
    for left, right, mask_l, mask_r, _ in fresh:
        for rgb, mask in ((left, mask_l), (right, mask_r)):
            pred = segment(rgb)
            assert pred.shape == mask.shape
            inter += int((pred & mask).sum())
            union += int((pred | mask).sum())
    assert inter / union > 0.5


def test_bad_weights_are_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot load segmentation weights"):
        Segmenter(tmp_path / "missing.pt")
    torch.save({"something": 1}, tmp_path / "other.pt")
    with pytest.raises(ConfigError, match="not a HOUSTON segmentation checkpoint"):
        Segmenter(tmp_path / "other.pt")
