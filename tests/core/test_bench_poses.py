"""A bench file with new poses reads back as those poses, and keeps everything else."""

from importlib import resources

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.bench_poses import dvrk_base_frame, with_poses
from houston.core.errors import ConfigError
from houston.core.transforms import make_T, so3_exp

SHIPPED = resources.files("houston.core").joinpath("bench.toml").read_text()


def test_new_poses_read_back_and_the_rest_is_carried_over(tmp_path):
    old = load_bench_config()
    base = make_T(so3_exp(np.array([0.01, -0.03, 0.05])), np.array([-0.11, 0.004, 0.163]))
    camera = make_T(so3_exp(np.array([-2.2, 0.02, 0.01])), np.array([0.003, -0.158, 0.193]))
    text = with_poses(SHIPPED, {"PSM1": base}, {"stereo": camera})
    path = tmp_path / "bench.toml"
    path.write_text(text)
    new = load_bench_config(path)
    np.testing.assert_allclose(new.arm("PSM1").T_world_base, base, atol=1e-8)
    np.testing.assert_allclose(new.stereo.T_world_camera, camera, atol=1e-8)
    assert new.arm("PSM2") == old.arm("PSM2") and new.overhead == old.overhead
    assert new.arm("PSM1").home_jp == old.arm("PSM1").home_jp and new.stereo.fx == old.stereo.fx
    assert text.count("#") == SHIPPED.count("#")  # the comments stay


def test_a_file_without_the_fields_is_refused():
    with pytest.raises(ConfigError, match=r"arms\.PSM1\.base_rpy_rad"):
        with_poses("[arms.PSM1]\nbase_position_m = [0, 0, 0]\n", {"PSM1": np.eye(4)}, {})


def test_the_dvrk_block_holds_the_transform():
    T = make_T(p=np.array([0.1, 0.2, 0.3]))
    block = dvrk_base_frame(T)["base_frame"]
    assert block["reference_frame"] == "camera" and np.allclose(block["transform"], T)
