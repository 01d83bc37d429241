"""Data generation: masks match the rendered needle, and an interrupted run resumes exactly."""

import numpy as np
import pytest

from houston.perception.dataset import load_dataset, read_manifest
from houston.server.datasets.segmentation_data import generate
from houston.sim.datagen_config import DatagenConfig

SMALL = DatagenConfig(floating=3, in_gripper=2, empty=2, window_width=160, window_height=120, seed=7)


def test_generates_the_three_sets_with_labels(tmp_path):
    sizes = generate(tmp_path, SMALL, progress=False)
    assert sizes == {"floating": 3, "in_gripper": 2, "empty": 2}
    for kind in ("floating", "in_gripper"):
        for sample in load_dataset(tmp_path / kind):
            assert sample.left.shape == (120, 160, 3)
            assert sample.entry["kind"] == kind
            T = np.array(sample.entry["T_left_needle"])
            assert T[2, 3] > 0.05  # in front of the camera
            assert sample.left_info.P[0, 3] == 0 and sample.right_info.P[0, 3] < 0
    gripper = load_dataset(tmp_path / "in_gripper")
    assert all("gripper_left" in s.entry for s in gripper)
    assert sum(s.left_mask.sum() for s in load_dataset(tmp_path / "floating")) > 50
    empty = load_dataset(tmp_path / "empty")
    assert all(s.entry["kind"] == "empty" and "gripper_left" in s.entry for s in empty)
    assert not any(s.left_mask.any() or s.right_mask.any() for s in empty)
    # the window is on the jaws: the tool's tip projects inside it
    for s in empty:
        x, y, z = s.entry["gripper_left"]
        u, v = (
            s.left_info.K[0, 0] * x / z + s.left_info.K[0, 2],
            s.left_info.K[1, 1] * y / z + s.left_info.K[1, 2],
        )
        assert 0 <= u < 160 and 0 <= v < 120


@pytest.mark.slow
def test_resume_produces_the_same_samples(tmp_path):
    generate(tmp_path / "a", SMALL, progress=False)
    partial = DatagenConfig(floating=1, in_gripper=0, empty=0, window_width=160, window_height=120, seed=7)
    generate(tmp_path / "b", partial, progress=False)
    generate(tmp_path / "b", SMALL, progress=False)
    a, b = read_manifest(tmp_path / "a" / "floating"), read_manifest(tmp_path / "b" / "floating")
    assert [e["T_left_needle"] for e in a] == [e["T_left_needle"] for e in b]
    np.testing.assert_array_equal(
        load_dataset(tmp_path / "a" / "floating")[2].left, load_dataset(tmp_path / "b" / "floating")[2].left
    )


@pytest.mark.slow
def test_in_gripper_pairs_say_whether_they_show_the_bench_look(tmp_path):
    from houston.core.segmentation_data import (
        APPEARANCE_FIELD,
        BENCH_APPEARANCE,
        RANDOMISED_APPEARANCE,
        is_bench_appearance,
    )

    cfg = DatagenConfig(floating=0, in_gripper=6, empty=0, window_width=160, window_height=120, seed=3)
    generate(tmp_path / "mixed", cfg, progress=False)
    looks = [s.entry[APPEARANCE_FIELD] for s in load_dataset(tmp_path / "mixed" / "in_gripper")]
    assert set(looks) <= {BENCH_APPEARANCE, RANDOMISED_APPEARANCE}
    bench_only = DatagenConfig(
        floating=0, in_gripper=3, empty=0, window_width=160, window_height=120, in_gripper_randomised=0.0
    )
    generate(tmp_path / "bench", bench_only, progress=False)
    assert all(is_bench_appearance(s.entry) for s in load_dataset(tmp_path / "bench" / "in_gripper"))
    every = DatagenConfig(
        floating=0, in_gripper=3, empty=0, window_width=160, window_height=120, in_gripper_randomised=1.0
    )
    generate(tmp_path / "random", every, progress=False)
    samples = load_dataset(tmp_path / "random" / "in_gripper")
    assert not any(is_bench_appearance(s.entry) for s in samples)
    assert is_bench_appearance({})  # entries from before the field are the bench's
