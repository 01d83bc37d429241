"""`houston eval --bench FILE`: the controller is told FILE, the simulator stays the shipped
bench, and a run folder made with one bench file refuses another."""

from importlib import resources

import numpy as np
import pytest

from houston.core.bench import load_bench_config
from houston.core.bench_poses import with_poses
from houston.core.errors import ConfigError, HoustonError
from houston.core.transforms import make_T
from houston.server.eval.evaluate import EvalConfig, RunFile

SHIPPED = resources.files("houston.core").joinpath("bench.toml").read_text()


def test_the_bench_file_is_what_the_controller_is_told(tmp_path):
    moved = make_T(p=np.array([0.005, 0.0, 0.0])) @ load_bench_config().arm("PSM2").T_world_base
    path = tmp_path / "told.toml"
    path.write_text(with_poses(SHIPPED, {"PSM2": moved}, {}))
    cfg = EvalConfig(suite="single", methods=("houston",), trials=1, configs=(0,), bench=path)
    options = cfg.sim_options()
    assert options.believed_bench is not None
    np.testing.assert_allclose(options.believed_bench.arm("PSM2").T_world_base, moved, atol=1e-8)
    assert EvalConfig(suite="single").sim_options().believed_bench is None
    assert cfg.run_identity()["bench"] == str(path)
    assert EvalConfig(suite="single").run_identity()["bench"] is None  # as runs before --bench read
    RunFile(tmp_path / "run", cfg).save()
    with pytest.raises(HoustonError, match="holds a run made with"):
        RunFile(tmp_path / "run", EvalConfig(suite="single", methods=("houston",), trials=1, configs=(0,)))


def test_a_missing_bench_file_is_refused():
    with pytest.raises(ConfigError, match="--bench"):
        EvalConfig(suite="single", bench=__import__("pathlib").Path("/no/such/bench.toml"))
