"""`houston bench grasp`: the policies' accuracy on stored demonstrations none of them trained on."""

import json
import shutil

import numpy as np
import pytest

from houston.control.demos import FAR_OFFSET_MM, MANIFEST, DemoDataset, OffsetConfig
from houston.core.records import read_jsonl
from houston.server.bench.grasp_accuracy import LARGE_ARM_ERROR_MM, grasp_accuracy
from houston.server.cli import main
from houston.server.datasets.demonstrations import collect_demonstrations
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def demos(tmp_path_factory):
    """Two fresh demonstrations of PSM2 receiving, at a seed no shipped policy trained on."""
    out = tmp_path_factory.mktemp("demos")
    world = SimWorld()
    try:
        collect_demonstrations(
            world,
            out,
            demos_per_arm=2,
            seed=4040,
            progress=False,
            offsets=OffsetConfig(placements=8),
            receivers=("PSM2",),
        )
    finally:
        world.close()
    return out


@pytest.mark.slow
def test_the_shipped_policies_vote_right_on_crops_they_never_saw_and_the_counts_add_up(demos):
    result = grasp_accuracy(demos)
    entries = DemoDataset(demos).entries()
    by_axis = {a.axis: a for a in result.axes}
    assert {a.arm for a in result.axes} == {"PSM2"} and set(by_axis) <= {"x", "y"}
    for axis, a in by_axis.items():
        mine = [e for e in entries if e["axis"] == axis]
        assert a.samples == len(mine) and a.far_samples == sum(
            abs(e["offset_mm"]) >= FAR_OFFSET_MM for e in mine
        )
        assert a.far_samples and a.far_accuracy > 0.7  # well above chance, where a wrong vote walks away
        # every crop says how far the arm's own error put the true jaws from the crop's centre
        assert all(len(e["arm_error_mm"]) == 3 for e in mine)
        large = [
            e
            for e in mine
            if abs(e["offset_mm"]) >= FAR_OFFSET_MM and np.hypot(*e["arm_error_mm"][:2]) >= LARGE_ARM_ERROR_MM
        ]
        assert a.large_error_samples == len(large)
    assert any(line.startswith("target: PSM2 pi_") for line in result.lines())


@pytest.mark.slow
def test_labels_turned_over_turn_the_accuracy_over(demos, tmp_path):
    flipped = tmp_path / "flipped"
    shutil.copytree(demos, flipped)
    entries = read_jsonl(flipped / MANIFEST)
    (flipped / MANIFEST).write_text("".join(json.dumps(e | {"label": -e["label"]}) + "\n" for e in entries))
    before = {a.axis: a for a in grasp_accuracy(demos).axes}
    after = {a.axis: a for a in grasp_accuracy(flipped).axes}
    for axis, a in before.items():
        assert after[axis].right == a.samples - a.right
        assert after[axis].far_right == a.far_samples - a.far_right


def test_the_command_refuses_a_folder_without_demonstrations(tmp_path, capsys):
    assert main(["bench", "grasp", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "no demonstrations in" in err and "Traceback" not in err
    assert not any(tmp_path.iterdir())  # a command that only reads makes nothing
    assert main(["bench", "grasp", "--data", str(tmp_path / "none")]) == 2
    assert "does not exist" in capsys.readouterr().err
