"""Grasp-policy training: the mirror augmentation and a tiny training that must learn."""

import json

import numpy as np
import pytest
import torch

from houston.control.demos import DemoDataset
from houston.control.grasp_net import Ensemble
from houston.control.grasp_train_config import GraspTrainConfig
from houston.control.train_grasp import FAR_ACCURACY_KEY, mirror_batch, train_grasp
from houston.core.errors import ConfigError


def _crops(n: int, h: int, w: int) -> torch.Tensor:
    crops = torch.zeros(n, 3, h, w)
    crops[:, 0, :, : w // 4] = 1.0  # red on the left
    crops[:, 1, : h // 4, :] = 1.0  # green on top
    return crops


@pytest.mark.slow
def test_mirror_flips_the_crop_along_its_axis_and_that_axis_label_only():
    x, y = _crops(64, 14, 20), _crops(64, 20, 7)
    targets = torch.tensor(np.random.default_rng(1).integers(0, 2, (64, 2)), dtype=torch.float32)
    (mx, my), mt = mirror_batch([x, y], targets, ("x", "y"), np.random.default_rng(2))
    flipped_x = mx[:, 0, :, -1].amax(dim=1) > 0  # red now on the right
    flipped_y = my[:, 1, -1, :].amax(dim=1) > 0  # green now at the bottom
    assert 10 < int(flipped_x.sum()) < 54 and 10 < int(flipped_y.sum()) < 54
    assert not torch.equal(flipped_x, flipped_y)  # each crop has its own coin
    torch.testing.assert_close(mt[:, 0], torch.where(flipped_x, 1 - targets[:, 0], targets[:, 0]))
    torch.testing.assert_close(mt[:, 1], torch.where(flipped_y, 1 - targets[:, 1], targets[:, 1]))
    # x crops flip left-right (rows unchanged), y crops top-bottom
    torch.testing.assert_close(mx[:, 1], x[:, 1])
    torch.testing.assert_close(my[:, 0], y[:, 0])


def _jaw_and_wire(rng: np.random.Generator, offset_px: int) -> np.ndarray:
    """A small (64, 96) crop: a thin dark wire somewhere near the middle and a grey jaw offset_px
    beside it."""
    crop = np.full((64, 96, 3), 200, np.uint8)
    wire = 48 + int(rng.integers(-12, 13))
    crop[:, wire - 1 : wire + 1] = 40
    jaw = wire + offset_px
    crop[10:30, jaw - 3 : jaw + 3] = 90
    return crop


@pytest.mark.slow
def test_a_tiny_training_learns_which_side_of_the_wire_the_jaw_is(tmp_path):
    rng = np.random.default_rng(0)
    dataset = DemoDataset(tmp_path / "demos")
    for demo in range(50):
        for _ in range(8):
            offset = int(rng.choice([-1, 1]) * rng.integers(4, 14))
            # the jaw right of the wire (+offset) must move -x
            crop, label = _jaw_and_wire(rng, offset), -int(np.sign(offset))
            dataset.append("PSM1", "x", crop, label, "auto", demo=demo, offset_mm=0.1 * offset)
    cfg = GraspTrainConfig(members=3, epochs=14, threads=1, only=("PSM1_x",), val_fraction=0.25)
    manifests = train_grasp(tmp_path / "demos", tmp_path / "out", cfg, progress=False)
    assert set(manifests) == {"PSM1_x"}
    manifest = manifests["PSM1_x"]
    assert manifest["val_accuracy"] > 0.85
    assert manifest[FAR_ACCURACY_KEY] >= manifest["val_accuracy"] - 0.05  # offsets of 0.4-1.3 mm
    curves = manifest["learning_curves"]
    assert len(curves) == 3 and all(len(c) == 14 for c in curves)
    for curve in curves:
        assert [p["epoch"] for p in curve] == list(range(1, 15))
        assert curve[-1]["train_loss"] < curve[0]["train_loss"]
        assert all(0.0 <= p["val_accuracy"] <= 1.0 for p in curve)
    ensemble = Ensemble.load(tmp_path / "out" / "grasp_PSM1_x.pt")  # runs the .onnx written beside it
    assert ensemble.direction(_jaw_and_wire(rng, 9)) == -1 and ensemble.direction(_jaw_and_wire(rng, -9)) == 1
    written = json.loads((tmp_path / "out" / "grasp_PSM1_x.json").read_text())
    assert written["command"].endswith("--only PSM1_x --grasp-epochs 14")
    assert written["config"]["mirror"] is True


def test_unknown_ensemble_names_are_refused():
    with pytest.raises(ConfigError, match="unknown ensembles"):
        GraspTrainConfig(only=("PSM3_x",))


def _jaw_demos(root, rng: np.random.Generator, demos: int, arm: str = "PSM1") -> DemoDataset:
    dataset = DemoDataset(root)
    for demo in range(demos):
        for _ in range(8):
            offset = int(rng.choice([-1, 1]) * rng.integers(4, 14))
            dataset.append(
                arm,
                "x",
                _jaw_and_wire(rng, offset),
                -int(np.sign(offset)),
                "auto",
                demo=demo,
                offset_mm=0.1 * offset,
            )
    return dataset


@pytest.mark.slow
def test_several_folders_pool_and_a_fine_tuning_starts_from_the_given_ensembles(tmp_path):
    rng = np.random.default_rng(3)
    _jaw_demos(tmp_path / "a", rng, 30)
    _jaw_demos(tmp_path / "b", rng, 30)  # the same demo numbers: other scenes all the same
    cfg = GraspTrainConfig(members=2, epochs=8, threads=1, only=("PSM1_x",), val_fraction=0.2)
    first = train_grasp([tmp_path / "a", tmp_path / "b"], tmp_path / "w0", cfg, progress=False)["PSM1_x"]
    assert first["train_samples"] + first["val_samples"] == 2 * 30 * 8
    assert first["val_samples"] == round(0.2 * 60) * 8  # whole demonstrations of either folder
    assert first["data"] == f"{tmp_path / 'a'} {tmp_path / 'b'}" and len(first["data_made_by"]) == 2
    assert "val_accuracy_before" not in first and "from" not in first

    _jaw_demos(tmp_path / "c", rng, 20)
    tuned_cfg = GraspTrainConfig(members=2, epochs=1, threads=1, only=("PSM1_x",), val_fraction=0.25, lr=1e-6)
    tuned = train_grasp(tmp_path / "c", tmp_path / "w1", tuned_cfg, progress=False, start=tmp_path / "w0")[
        "PSM1_x"
    ]
    # at a learning rate that leaves the weights nearly where they were, a fine-tuning keeps what
    # the start knew: the jaw's side, on scenes neither saw (a network trained anew would guess)
    assert tuned["val_accuracy_before"] > 0.8
    assert abs(tuned["val_accuracy"] - tuned["val_accuracy_before"]) <= 0.1
    assert tuned["from"] == str(tmp_path / "w0") and tuned["from_made_by"] == first["command"]
    assert f"--from {tmp_path / 'w0'}" in tuned["command"]
    fresh = train_grasp(tmp_path / "c", tmp_path / "w2", tuned_cfg, progress=False)["PSM1_x"]
    assert fresh["val_accuracy"] < 0.75


def test_a_fine_tuning_needs_the_ensemble_it_starts_from(tmp_path):
    _jaw_demos(tmp_path / "c", np.random.default_rng(4), 3)
    cfg = GraspTrainConfig(members=1, epochs=1, threads=1, only=("PSM2_x",))
    with pytest.raises(ConfigError, match=r"has no grasp_PSM2_x\.pt"):
        train_grasp(tmp_path / "c", tmp_path / "w", cfg, progress=False, start=tmp_path / "c")


@pytest.mark.slow
def test_a_fine_tuning_writes_a_whole_set_what_it_did_not_train_copied_from_its_start(tmp_path):
    _jaw_demos(tmp_path / "c", np.random.default_rng(5), 6)
    cfg = GraspTrainConfig(members=1, epochs=1, threads=1, only=("PSM1_x",))
    start = tmp_path / "start"
    train_grasp(tmp_path / "c", start, cfg, progress=False)
    others = ("grasp_PSM1_y", "grasp_PSM2_x", "grasp_PSM2_y", "grasp_PSM1_xy", "grasp_PSM2_xy")
    for name in others:
        for suffix in (".pt", ".json", ".onnx", ".onnx.json"):
            (start / f"{name}{suffix}").write_text(f"{name}{suffix}")
    out = tmp_path / "out"
    out.mkdir()
    (out / "grasp_PSM1_y.pt").write_text("trained here before")  # another process's: kept
    train_grasp(tmp_path / "c", out, cfg, progress=False, start=start)
    assert (out / "grasp_PSM1_y.pt").read_text() == "trained here before"
    for name in others[1:]:
        for suffix in (".pt", ".json", ".onnx", ".onnx.json"):
            assert (out / f"{name}{suffix}").read_text() == f"{name}{suffix}"
    assert json.loads((out / "grasp_PSM1_x.json").read_text())["from"] == str(start)
