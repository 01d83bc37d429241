"""The runtime segmenter (ONNX Runtime) and the shipped weights, checked on freshly rendered images."""

import subprocess
import sys

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception.segnet import NO_SIM_WEIGHTS, Segmenter, WeightsInfo, shipped_weights
from houston.sim.datagen import in_gripper_sample
from houston.sim.datagen_config import DatagenConfig
from houston.sim.world import SimWorld

# Prepended to a subprocess's code: a finder that refuses torch, as the base install lacks it.
NO_TORCH = """
import sys
class NoTorch:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] == "torch":
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, NoTorch())
"""


def test_shipped_weights_have_a_manifest_saying_how_they_were_made():
    for name in ("segnet.pt", NO_SIM_WEIGHTS):
        info = WeightsInfo.read(shipped_weights(name))
        assert info.path.stat().st_size < 1_000_000
        assert info.path.with_suffix(".onnx").stat().st_size < 1_000_000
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


@pytest.mark.slow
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


def test_any_image_size_is_segmented_at_its_own_size_and_a_pair_as_one_batch(fresh):
    segment = Segmenter()
    left, right = fresh[0][0], fresh[0][1]
    odd = left[:101, :203]
    assert segment(odd).shape == (101, 203)
    p_left, p_right = segment.probabilities(left, right)
    np.testing.assert_allclose(p_left, segment.probabilities(left)[0], atol=1e-6)
    assert p_left.dtype == np.float32 and 0 <= p_left.min() and p_left.max() <= 1
    mask_l, mask_r = segment.pair(left, right)
    np.testing.assert_array_equal(mask_l, p_left > 0.5)
    np.testing.assert_array_equal(mask_r, p_right > 0.5)


def test_the_runtime_segments_without_torch():
    code = NO_TORCH + (
        "import numpy as np; from houston.perception.segnet import shipped_segmenter;"
        "print(shipped_segmenter()(np.zeros((48, 64, 3), np.uint8)).shape)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "(48, 64)"


def test_bad_weights_are_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match=r"cannot load segmentation weights .*No such file"):
        Segmenter(tmp_path / "missing.pt")
    (tmp_path / "only.pt").write_bytes(b"a checkpoint without its export")
    with pytest.raises(ConfigError, match=r"no only\.onnx beside it; export it with `houston export onnx"):
        Segmenter(tmp_path / "only.pt")
    (tmp_path / "other.onnx").write_bytes(b"not a model")
    with pytest.raises(ConfigError, match="not an ONNX model"):
        Segmenter(tmp_path / "other.onnx")
    with pytest.raises(ConfigError, match=r"a \.pt checkpoint or its \.onnx export"):
        Segmenter(tmp_path / "weights.bin")
