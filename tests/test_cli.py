"""The `houston` command line."""

import subprocess
import sys

import pytest

from houston.server.cli import format_grid, main
from houston.sim.scripted import HandoverOutcome


def test_demo_prints_what_happened(capsys):
    assert main(["demo", "--config", "4", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "presents the needle" in out
    assert any(line.split(":")[0] in ("SUCCESS", "FAILURE") for line in out.splitlines())


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["demo", "--config", "28"], "configuration id 28 is unknown"),
        (["demo", "--needle", "0"], "needle: unknown id 0"),
        (["demo", "--bench", "/no/such/bench.toml"], "cannot read bench config"),
        (["grid", "--cable-scale", "-1"], "--cable-scale must be a non-negative number"),
    ],
)
def test_bad_input_is_a_one_line_error(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_bench_sim_prints_figures(capsys):
    assert main(["bench", "sim", "--repeats", "1", "--camera-scale", "0.1"]) == 0
    out = capsys.readouterr().out
    for key in (
        "render stereo_left",
        "render overhead",
        "physics steps/s",
        "reset",
        "simulated s per wall s",
    ):
        assert key in out


def test_urdf_and_snapshot(tmp_path, capsys):
    assert main(["urdf", "--out", str(tmp_path / "psm.urdf")]) == 0
    assert "<robot" in (tmp_path / "psm.urdf").read_text()
    assert main(["snapshot", "--out", str(tmp_path / "s.png"), "--camera", "overhead", "--no-present"]) == 0
    assert (tmp_path / "s.png").stat().st_size > 1000


def test_format_grid_table():
    outcomes = [
        HandoverOutcome(0, "toward/end/0deg", "PSM1", "PSM2", True, "ok", 2.0, 0.1),
        HandoverOutcome(0, "toward/end/0deg", "PSM2", "PSM1", False, "dropped", 2.0, 0.1),
    ]
    lines = format_grid(outcomes)
    assert "ok" in lines[1] and "MISS" in lines[1]
    assert lines[-1].startswith("open-loop success: 1/2 = 50.0%")


def test_console_script_runs():
    result = subprocess.run(
        [sys.executable, "-m", "houston.server.cli", "demo", "--config", "1"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert "scorer:" in result.stdout
    assert "pybullet build time" not in result.stdout + result.stderr


def test_bench_bus_prints_figures(capsys):
    from tests.conftest import free_port

    assert main(["bench", "bus", "--duration-s", "1", "--endpoint", f"tcp/127.0.0.1:{free_port()}"]) == 0
    out = capsys.readouterr().out
    assert "latency stamp->decoded: median" in out
    assert "overhead/image_raw" in out and "dropped" in out
    assert "sensor_msgs/Image 1920x1080 rgb8" in out


def test_keys_prints_the_table(capsys):
    assert main(["keys"]) == 0
    assert (
        "| `{arm}/servo_jp` | sensor_msgs/msg/JointState | controller -> robot |" in capsys.readouterr().out
    )
