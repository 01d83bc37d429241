"""Segmentation training: augmented batches drawn from the sets by share, the No-Sim-Data
ablation on the bench's own look only, and weights written with their manifest and export."""

import json

import numpy as np
import pytest

from houston.core.segmentation_data import is_bench_appearance
from houston.perception.dataset import load_dataset
from houston.perception.train_config import TrainConfig
from houston.perception.train_seg import _batch, train_segmentation
from houston.server.datasets.segmentation_data import generate
from houston.sim.datagen_config import DatagenConfig

pytest.importorskip("torch")


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("seg")
    generate(
        root,
        DatagenConfig(floating=4, in_gripper=8, empty=4, window_width=160, window_height=128, seed=2),
        progress=False,
    )
    return root


def _images(n, value, size=160):
    rgb = [np.full((size, size, 3), value, np.uint8) for _ in range(n)]
    return rgb, [np.zeros((size, size), bool) for _ in range(n)]


def test_a_batch_mixes_the_sets_by_share_and_is_unit_rgb():
    dark, bright = _images(3, 20), _images(3, 240)
    cfg = TrainConfig(batch_size=64, crop_px=32, augment_camera=False)
    x, y = _batch([(*dark, 0.25), (*bright, 0.75)], cfg, np.random.default_rng(0))
    assert tuple(x.shape) == (64, 3, 32, 32) and tuple(y.shape) == (64, 1, 32, 32)
    share_bright = float((x.mean(dim=(1, 2, 3)) > 0.5).float().mean())
    assert 0.6 < share_bright < 0.9
    augmented, _ = _batch([(*dark, 1.0)], TrainConfig(batch_size=8, crop_px=32), np.random.default_rng(0))
    assert 0.0 <= float(augmented.min()) and float(augmented.max()) <= 1.0
    assert float(augmented.std()) > 0.0  # the camera effects vary a flat grey


def test_bad_shares_are_refused():
    from houston.core.errors import ConfigError

    with pytest.raises(ConfigError, match="--floating-share"):
        TrainConfig(finetune_floating_share=1.0)
    with pytest.raises(ConfigError, match="--empty-share"):
        TrainConfig(empty_share=0.5)


@pytest.mark.slow
def test_training_writes_weights_manifest_and_export_and_no_sim_keeps_the_bench_look(data, tmp_path):
    cfg = TrainConfig(pretrain_epochs=1, finetune_epochs=1, batch_size=4, crop_px=64, threads=1)
    manifest = train_segmentation(data, tmp_path / "w.pt", cfg, progress=False)
    assert (tmp_path / "w.pt").exists() and (tmp_path / "w.onnx").exists()
    assert json.loads((tmp_path / "w.json").read_text())["config"]["augment"]["p_jpeg"] == cfg.augment.p_jpeg
    assert manifest["in_gripper_train"] + manifest["in_gripper_val"] == 8
    assert manifest["empty_train"] + manifest["empty_val"] == 4 and "empty_val_images_with_needle" in manifest
    assert "--arch unet" in manifest["command"]
    bench = sum(is_bench_appearance(s.entry) for s in load_dataset(data / "in_gripper"))
    assert 0 < bench < 8, "the fixture's seed gives both looks"
    no_sim = TrainConfig(
        pretrain_epochs=0, finetune_epochs=1, batch_size=4, crop_px=64, threads=1, no_sim=True
    )
    manifest = train_segmentation(data, tmp_path / "n.pt", no_sim, progress=False)
    assert manifest["in_gripper_train"] + manifest["in_gripper_val"] == bench
    assert manifest["floating_train"] == 0


def test_fine_tuning_starts_from_the_weights_and_needs_only_labelled_pairs(data, tmp_path):
    import shutil

    labels = tmp_path / "labels"
    shutil.copytree(data / "in_gripper", labels / "in_gripper")  # a lab's labels: no other set
    cfg = TrainConfig(pretrain_epochs=0, finetune_epochs=1, batch_size=4, crop_px=64, threads=1)
    start = train_segmentation(data, tmp_path / "start.pt", cfg, progress=False)
    manifest = train_segmentation(
        labels, tmp_path / "tuned.pt", cfg, progress=False, start=tmp_path / "start.pt"
    )
    assert manifest["from"] == str(tmp_path / "start.pt") and "--from" in manifest["command"]
    assert manifest["iou_in_gripper_val_before"] == start["iou_in_gripper_val"]  # the same held-out pairs
    assert manifest["floating_train"] == 0 and manifest["empty_train"] == 0
    assert (tmp_path / "tuned.onnx").exists()
    alone = TrainConfig(
        pretrain_epochs=2, finetune_epochs=1, batch_size=4, crop_px=64, threads=1, no_sim=True
    )
    assert train_segmentation(labels, tmp_path / "alone.pt", alone, progress=False)["floating_train"] == 0
