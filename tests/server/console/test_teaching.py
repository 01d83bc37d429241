"""The console's teaching loop: train the receiver's policies into a new folder that carries the
rest over, compare with the ones in use; the session puts them to work and goes back."""

import json

import pytest

from houston.control.grasp_net import policy_path
from houston.control.grasp_train_config import GraspTrainConfig
from houston.core.errors import ConfigError, Stopped
from houston.server.console.teaching import held_out_accuracy, next_weights_folder, train_receiver
from tests.server.console.conftest import write_tiny_demos

TINY = GraspTrainConfig(members=2, epochs=1, threads=1)


def test_folders_are_numbered_and_the_shipped_accuracy_is_read(tmp_path):
    assert next_weights_folder(tmp_path / "none") == tmp_path / "none" / "0000"
    (tmp_path / "0000").mkdir()
    (tmp_path / "0003").mkdir()
    assert next_weights_folder(tmp_path) == tmp_path / "0004"
    shipped = json.loads(policy_path(None, "PSM2", "x").with_suffix(".json").read_text())["val_accuracy"]
    assert held_out_accuracy(None, "PSM2", "x") == pytest.approx(shipped)
    assert held_out_accuracy(tmp_path, "PSM2", "x") is None


@pytest.mark.slow
def test_train_receiver_writes_the_arm_and_carries_the_rest_over(tmp_path, tiny_demos):
    demos = tiny_demos("PSM2")
    ticks = []
    trained = train_receiver(demos, tmp_path / "grasp", None, "PSM2", TINY, lambda d, t: ticks.append((d, t)))
    assert trained.folder == tmp_path / "grasp" / "0000" and trained.arm == "PSM2"
    assert ticks[-1] == (4, 4)  # 2 ensembles x 2 members x 1 epoch
    for axis in ("x", "y"):
        made = json.loads(policy_path(trained.folder, "PSM2", axis).with_suffix(".json").read_text())
        assert (
            made["command"].startswith("houston train grasp")
            and made["val_accuracy"] == trained.new_accuracy[axis]
        )
        assert trained.current_accuracy[axis] == held_out_accuracy(None, "PSM2", axis)
        carried = policy_path(trained.folder, "PSM1", axis)
        assert carried.read_bytes() == policy_path(None, "PSM1", axis).read_bytes()
        assert carried.with_suffix(".onnx").is_file()
    assert any("pi_x: held-out accuracy" in line for line in trained.lines())


@pytest.mark.slow
def test_a_stopped_or_refused_training_leaves_no_folder(tmp_path, tiny_demos):
    demos = tiny_demos("PSM2")

    def stop(done, total):
        raise Stopped("stop requested")

    with pytest.raises(Stopped):
        train_receiver(demos, tmp_path / "grasp", None, "PSM2", TINY, stop)
    with pytest.raises(ConfigError, match="PSM1's pi_x has 0 labelled crops"):
        train_receiver(demos, tmp_path / "grasp", None, "PSM1", TINY)
    assert list((tmp_path / "grasp").iterdir()) == []


def test_too_few_labels_is_refused_before_anything_is_written_saying_how_many_more(tmp_path):
    write_tiny_demos(tmp_path / "demos", "PSM2", demos=3, per_demo=2)  # 6 crops per axis
    with pytest.raises(ConfigError) as refused:
        train_receiver(tmp_path / "demos", tmp_path / "grasp", None, "PSM2", TINY)
    assert str(refused.value) == (
        "PSM2's pi_x has 6 labelled crops and Train needs 10: label 4 more along x on the Label tab "
        "(Position, then the arrows), then Train"
    )
    assert not (tmp_path / "grasp").exists()
