"""Bench configuration: the shipped file loads; bad values are one-line errors naming the field."""

import tomllib
from importlib import resources

import numpy as np
import pytest

from houston.core.bench import load_bench_config, parse_bench_config
from houston.core.errors import ConfigError


def shipped() -> dict:
    return tomllib.loads(resources.files("houston.core").joinpath("bench.toml").read_text())


def test_shipped_bench_loads():
    bench = load_bench_config()
    assert bench.stereo.width == 1280 and bench.stereo.height == 720
    assert bench.stereo.baseline_m == pytest.approx(0.063)
    assert bench.overhead.width == 1920 and bench.overhead.height == 1080
    T = bench.overhead.T_world_camera
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-9)  # overhead looks straight down


@pytest.mark.parametrize(
    ("section", "key", "value", "message"),
    [
        (("cameras", "stereo"), "width", -3, "cameras.stereo.width: must be a positive integer"),
        (("cameras", "overhead"), "fx", 0.0, "cameras.overhead.fx: must be a positive number"),
        (("cameras", "stereo"), "baseline_m", 0.0, "cameras.stereo.baseline_m: must be positive"),
        (("arms", "PSM1"), "home_jp", [0.0, 1.0], "arms.PSM1.home_jp: expected 6"),
        (("arms", "PSM2"), "colour", "red", "arms.PSM2: unknown field"),
        (("world",), "physics_dt_s", -1.0, "world.physics_dt_s: must be a positive number"),
        (("cameras", "stereo"), "up", [0.0, 0.7, -0.8], "cameras.stereo: look_at: up vector is parallel"),
    ],
)
def test_bad_values_name_the_field(section, key, value, message):
    data = shipped()
    node = data
    for part in section:
        node = node[part]
    node[key] = value
    if key == "up":
        node["position_m"], node["look_at_m"] = [0.0, 0.0, 0.0], [0.0, 0.7, -0.8]
    with pytest.raises(ConfigError, match=message.replace(".", r"\.")):
        parse_bench_config(data)


def test_missing_section_and_unreadable_file(tmp_path):
    data = shipped()
    del data["cameras"]["overhead"]
    with pytest.raises(ConfigError, match=r"cameras\.overhead: missing section"):
        parse_bench_config(data)
    with pytest.raises(ConfigError, match="cannot read bench config"):
        load_bench_config(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[world\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_bench_config(bad)


def test_camera_scale_scales_intrinsics():
    bench = load_bench_config().with_camera_scale(0.25)
    assert (bench.stereo.width, bench.stereo.height) == (320, 180)
    assert bench.stereo.fx == pytest.approx(175.0)
