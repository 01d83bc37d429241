"""The segmentation network in torch (training and export)."""

import pytest
import torch

from houston.core.errors import ConfigError
from houston.perception.segnet import shipped_weights
from houston.perception.segnet_torch import SegNet, is_segmentation_checkpoint, load_segnet


def test_network_is_fully_convolutional():
    net = SegNet(8).eval()
    with torch.inference_mode():
        assert net(torch.rand(1, 3, 48, 64)).shape == (1, 1, 48, 64)
        assert net(torch.rand(2, 3, 96, 32)).shape == (2, 1, 96, 32)
    assert sum(p.numel() for p in net.parameters()) < 100_000


def test_the_shipped_checkpoint_loads_in_eval_mode():
    net = load_segnet(shipped_weights())
    assert not net.training and net.width == 8


def test_bad_checkpoints_are_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="cannot load segmentation weights"):
        load_segnet(tmp_path / "missing.pt")
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ConfigError, match=r"not a checkpoint \("):
        load_segnet(tmp_path / "junk.pt")
    torch.save({"something": 1}, tmp_path / "other.pt")
    assert not is_segmentation_checkpoint(torch.load(tmp_path / "other.pt", weights_only=True))
    with pytest.raises(ConfigError, match="not a HOUSTON segmentation checkpoint"):
        load_segnet(tmp_path / "other.pt")
