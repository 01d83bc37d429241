"""The segmentation networks in torch (training and export)."""

import pytest
import torch

from houston.core.errors import ConfigError
from houston.perception.segnet import DETECTOR_WEIGHTS, shipped_weights
from houston.perception.segnet_torch import (
    ARCHITECTURES,
    CELL_PX,
    DEFAULT_ARCHITECTURE,
    DEFAULT_WIDTHS,
    PatchNet,
    checkpoint_state,
    is_segmentation_checkpoint,
    load_segnet,
    make_segnet,
)


@pytest.mark.parametrize("arch", sorted(ARCHITECTURES))
def test_every_network_is_fully_convolutional(arch):
    net = make_segnet(arch, DEFAULT_WIDTHS[arch]).eval()
    with torch.inference_mode():
        assert net(torch.rand(1, 3, 48, 64)).shape == (1, 1, 48, 64)
        assert net(torch.rand(2, 3, 96, 32)).shape == (2, 1, 96, 32)
    assert sum(p.numel() for p in net.parameters()) < 100_000


def test_a_patch_cell_gives_its_own_pixels():
    """Changing one input pixel changes the logits of its own cell's pixels, not only its
    neighbourhood's: the head gives each of a cell's CELL_PX**2 pixels its own output."""
    torch.manual_seed(0)
    net = PatchNet(8).eval()
    x = torch.rand(1, 3, 32, 32)
    with torch.inference_mode():
        base = net(x)[0, 0]
        changed = x.clone()
        changed[0, :, 13, 13] += 0.5
        diff = (net(changed)[0, 0] - base).abs()
    cell = diff[12:16, 12:16]
    assert float(cell.min()) > 0  # every pixel of the cell moved, each by its own weight
    assert len(torch.unique(cell.round(decimals=6))) > 1
    assert 12 // CELL_PX == 13 // CELL_PX


def test_the_shipped_checkpoints_load_in_eval_mode_and_a_checkpoint_round_trips(tmp_path):
    net = load_segnet(shipped_weights())
    assert not net.training and net.width == DEFAULT_WIDTHS[DEFAULT_ARCHITECTURE]
    assert isinstance(net, ARCHITECTURES[DEFAULT_ARCHITECTURE])
    assert isinstance(load_segnet(shipped_weights(DETECTOR_WEIGHTS)), PatchNet)
    for arch in ARCHITECTURES:
        torch.save(checkpoint_state(make_segnet(arch, 4)), tmp_path / f"{arch}.pt")
        loaded = load_segnet(tmp_path / f"{arch}.pt")
        assert isinstance(loaded, ARCHITECTURES[arch]) and loaded.width == 4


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
    state = checkpoint_state(make_segnet("patch", 8))
    torch.save({**state, "width": 16}, tmp_path / "mismatch.pt")
    with pytest.raises(ConfigError, match="do not fit a PatchNet of width 16"):
        load_segnet(tmp_path / "mismatch.pt")
    torch.save({**state, "arch": "resnet"}, tmp_path / "arch.pt")
    with pytest.raises(ConfigError, match="unknown segmentation architecture 'resnet'"):
        load_segnet(tmp_path / "arch.pt")
