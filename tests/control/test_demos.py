"""Grasp demonstrations: append-only crash-safe dataset, operator arrows, automatic offsets."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from houston.control.crops import CROPS, crop_roi, jaw_point
from houston.control.demos import DemoDataset, OffsetConfig, OperatorLabeller, auto_offsets
from houston.core.errors import ConfigError
from houston.sim.arm import SimArm
from houston.sim.sim_camera import SimCamera
from houston.sim.world import SimWorld


def crop(i):
    return np.full((14, 20, 3), i % 255, dtype=np.uint8)


def test_append_load_and_undo(tmp_path):
    data = DemoDataset(tmp_path)
    data.append("PSM1", "x", crop(1), 1, "auto", offset_mm=-1.0)
    data.append("PSM1", "y", crop(2), -1, "operator")
    data.append("PSM2", "x", crop(3), -1, "auto")
    crops, labels = DemoDataset(tmp_path).load("PSM1", "x")
    assert len(crops) == 1 and labels.tolist() == [1] and crops[0].shape == (14, 20, 3)
    assert data.undo_last()["arm"] == "PSM2"
    assert [e["id"] for e in DemoDataset(tmp_path).entries()] == [0, 1]
    with pytest.raises(ConfigError):
        data.append("PSM1", "z", crop(4), 1, "auto")


def test_a_writer_killed_mid_sample_loses_only_that_sample(tmp_path):
    script = textwrap.dedent(
        f"""
        import numpy as np
        from houston.control.demos import DemoDataset
        d = DemoDataset({str(tmp_path)!r})
        i = 0
        while True:
            d.append("PSM1", "x", np.zeros((400, 400, 3), np.uint8), 1, "auto")
            print(i, flush=True)
            i += 1
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    last = [int(proc.stdout.readline()) for _ in range(6)][-1]
    proc.kill()
    proc.wait()
    data = DemoDataset(tmp_path)
    ids = [e["id"] for e in data.entries()]
    assert ids == list(range(len(ids))) and len(ids) >= last + 1
    data.append("PSM1", "y", crop(0), -1, "operator")
    assert len(DemoDataset(tmp_path).entries()) == len(ids) + 1


@pytest.fixture(scope="module")
def sim():
    world = SimWorld()
    world.reset(3, seed=1)
    yield world
    world.close()


def test_operator_arrow_moves_the_arm_and_records_the_label(sim, tmp_path):
    arm = SimArm(sim, "PSM2")
    cameras = {n: SimCamera(sim, n) for n in ("stereo_left", "overhead")}
    labeller = OperatorLabeller(DemoDataset(tmp_path), arm, cameras)
    before = arm.measured_cp()[:3, 3]
    labeller.press("x", -1)
    moved = arm.measured_cp()[:3, 3] - before
    assert moved[0] == pytest.approx(-0.001, abs=2e-4)
    entry = labeller.dataset.entries()[-1]
    assert (entry["axis"], entry["label"], entry["source"]) == ("x", -1, "operator")
    assert labeller.undo()["id"] == entry["id"] and not labeller.dataset.entries()


def test_auto_offsets_label_the_direction_that_undoes_the_true_offset(sim, tmp_path):
    arm = SimArm(sim, "PSM2")
    cameras = {n: SimCamera(sim, n) for n in ("stereo_left", "overhead")}
    start = sim.T_world_tool_true("PSM2")[:3, 3].copy()
    T_start = arm.measured_cp()

    def true_offset():
        return sim.T_world_tool_true("PSM2")[:3, 3] - start

    cfg = OffsetConfig(placements=6)
    rng = np.random.default_rng(0)
    stored = auto_offsets(DemoDataset(tmp_path), arm, cameras, true_offset, rng, cfg, demo=7)
    dataset = DemoDataset(tmp_path)
    entries = dataset.entries()
    assert stored == len(entries) >= 6
    for e in entries:
        assert e["label"] == -np.sign(e["offset_mm"]) and abs(e["offset_mm"]) >= cfg.min_offset_mm
        assert e["demo"] == 7 and dataset.read_crop(e).shape[:2] == (
            CROPS[e["axis"]].height,
            CROPS[e["axis"]].width,
        )
    assert {e["axis"] for e in entries} == {"x", "y"}
    assert all(x["placement"] == y["placement"] for x, y in dataset.pairs("PSM2"))
    np.testing.assert_allclose(arm.measured_cp()[:3, 3], T_start[:3, 3], atol=2e-4)


def test_auto_offset_crops_follow_the_encoder_jaws_with_a_random_shift(sim, tmp_path):
    """As in the trials the crop is centred on the kinematic jaws; the random shift keeps the
    jaws' place in the crop from giving the label away."""
    arm = SimArm(sim, "PSM2")
    cameras = {n: SimCamera(sim, n) for n in ("stereo_left", "overhead")}
    seen = []

    class Recording:
        def __init__(self, camera):
            self.camera = camera
            self.info, self.T_world_camera = camera.info, camera.T_world_camera

        def read(self, roi=None):
            seen.append((roi, crop_roi(self.camera, jaw_point(arm), CROPS["x"])))
            return self.camera.read(roi)

    def run(shift_mm):
        seen.clear()
        auto_offsets(
            DemoDataset(tmp_path / str(shift_mm)),
            arm,
            {n: Recording(c) for n, c in cameras.items()},
            lambda: np.array([0.003, 0.003, 0.0]),
            np.random.default_rng(1),
            OffsetConfig(placements=4, window_shift_mm=shift_mm),
        )
        return [(r.u0 - j.u0, r.v0 - j.v0) for r, j in seen if r.width == CROPS["x"].width]

    unshifted = run(0.0)  # encoder noise may move the jaws' projection by a pixel between reads
    assert len(unshifted) == 4 and all(abs(du) <= 1 and abs(dv) <= 1 for du, dv in unshifted)
    shifted = run(4.0)
    assert len(set(shifted)) == 4 and max(abs(du) for du, _ in shifted) <= 4 * 3.3 + 1


def test_with_the_wire_direction_only_the_offset_across_it_is_labelled(sim, tmp_path):
    arm = SimArm(sim, "PSM2")
    cameras = {n: SimCamera(sim, n) for n in ("stereo_left", "overhead")}
    along_x = np.array([1.0, 0.0, 0.0])
    # The jaws are 3 mm off along the wire (x) and 1 mm across it (y).
    stored = auto_offsets(
        DemoDataset(tmp_path),
        arm,
        cameras,
        lambda: np.array([0.003, 0.001, 0.0]),
        np.random.default_rng(2),
        OffsetConfig(placements=2),
        wire_tangent=along_x,
    )
    entries = DemoDataset(tmp_path).entries()
    assert stored == len(entries) == 2 and {e["axis"] for e in entries} == {"y"}
    assert all(e["label"] == -1 and e["offset_mm"] == pytest.approx(1.0) for e in entries)
