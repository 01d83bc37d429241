"""The `houston` command line."""

import json
import os
import subprocess
import sys

import pytest

from houston.server.cli import main
from houston.server.datasets.open_loop_handover import HandoverOutcome, format_grid


@pytest.mark.slow  # one full HOUSTON trial: about 10 s
def test_demo_runs_houston_and_says_what_happened(capsys):
    assert main(["demo", "--config", "4", "--seed", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    events = [line for line in lines if line.startswith("[")]
    assert events and "PSM1 looks for the needle (acquisition)" in events[0]  # each event as it happens
    verdicts = [line for line in lines if line.split(":")[0] in ("SUCCESS", "FAILURE")]
    assert len(verdicts) == 1 and (verdicts[0].startswith("SUCCESS") or " phase (scorer" in verdicts[0])
    summary = lines[-1]
    assert summary.startswith("What it did: in start configuration 4 (toward/end/120deg; seed 2)")
    assert "PSM1 (left arm) handed needle 1" in summary and "to PSM2 (right arm)" in summary
    assert "method HOUSTON" in summary and "simulated s in" in summary and "wall s" in summary


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["demo", "--config", "28"], "configuration id 28 is unknown"),
        (["demo", "--needle", "0"], "needle: unknown id 0"),
        (["demo", "--bench", "/no/such/bench.toml"], "cannot read bench config"),
        (["grid", "--cable-scale", "-1"], "--cable-scale must be a non-negative number"),
        (["demo", "--seed", "-1"], "--seed must be >= 0, got -1"),
        (["grid", "--needle", "5"], "needle: unknown id 5"),
        (["snapshot", "--out", "x.png", "--config", "-1"], "configuration id -1 is unknown"),
        (["bench", "sim", "--camera-scale", "5"], "--camera-scale must be in (0, 4]"),
        (["bench", "bus", "--duration-s", "0"], "--duration-s must be a positive number"),
        (
            ["bench", "bus", "--endpoint", "127.0.0.1:7450"],
            "--endpoint must be a zenoh endpoint tcp/HOST:PORT",
        ),
        (["sim", "--listen", "tcp/127.0.0.1:99999"], "--listen must be a zenoh endpoint"),
        (["sim", "--connect", "tcp/127.0.0.1:7447", "nowhere"], "--connect must be a zenoh endpoint"),
        (["sim", "--realtime-factor", "101"], "--realtime-factor must be in 0..100"),
        (["sim", "--camera-rate-hz", "0"], "--camera-rate-hz must be a positive number"),
        (["robot", "--timeout-s", "-1"], "--timeout-s must be a positive number"),
        (["robot", "--connect", "localhost"], "--connect must be a zenoh endpoint"),
        (["datagen", "--out", "unused", "--in-gripper", "-1"], "--in-gripper must be >= 0"),
        (["collect", "--out", "unused", "--demos", "0"], "--demos must be >= 1"),
        (["handover", "--repeat", "0"], "--repeat must be >= 1, got 0"),
        (["handover", "--seed", "-3"], "--seed must be >= 0"),
        (["eval", "single", "--out", "unused", "--seed", "-1"], "--seed must be >= 0"),
        (["eval", "single", "--out", "unused", "--workers", "0"], "--workers must be >= 1"),
        (["eval", "single", "--out", "unused", "--configs", "28"], "--configs must be ids in 0..27"),
        (["console", "--port", "70000"], "--port must be in 0..65535"),
        (["console", "--connect", "7447"], "--connect must be a zenoh endpoint"),
        (["drive", "acquire", "jump"], "unknown action 'jump'"),
        (["drive", "reset:28"], "CONFIG must be a configuration id 0..27, after reset only"),
        (["drive", "--url", "127.0.0.1:8080"], "--url must be http://HOST:PORT"),
        (["drive", "--timeout-s", "0"], "--timeout-s must be a positive number"),
        (
            [
                "estimate",
                *[f"--{k}=unused" for k in ("left", "right", "left-info", "right-info")],
                "--radius",
                "1",
            ],
            "--radius must be within 0.001..0.05 m",
        ),
        (["estimate", "--dir", "unused", "--left", "l.png"], "--dir and --left are alternatives"),
        (["estimate", "--dir", "unused", "--gripper", "0,0,0.2"], "--dir and --gripper are alternatives"),
        (["estimate"], "give --dir DIR, or --left, --right, --left-info and --right-info"),
        (["estimate", "--left", "l.png", "--right", "r.png"], "missing --left-info, --right-info"),
        (
            ["estimate", *[f"--{k}=unused" for k in ("left", "right", "left-info", "right-info")]],
            "--radius (the needle radius in metres, 0.001..0.05) is required",
        ),
        (["estimate", "--dir", "/no/such/folder"], "--dir /no/such/folder does not exist"),
        (["estimate", "--dir", "/", "--radius", "0"], "--radius must be within 0.001..0.05 m"),
        (["snapshot", "--stereo", "--out", "x", "--camera", "overhead"], "--camera names one camera"),
        (["snapshot", "--stereo", "--out", "x", "--camera-scale", "0"], "--camera-scale must be in (0, 4]"),
    ],
)
def test_bad_input_is_a_one_line_error(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_console_script_runs():
    result = subprocess.run(
        [sys.executable, "-m", "houston.server.cli", "demo", "--config", "1"], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    assert "scorer:" in result.stdout
    assert "pybullet build time" not in result.stdout + result.stderr


@pytest.mark.bus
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


@pytest.fixture(scope="module")
def pair_on_disk(tmp_path_factory):
    """A rendered bench window pair with its calibrations, written as a user's files."""
    import cv2
    import numpy as np

    from houston.core.interfaces import CameraInfo
    from houston.perception.calibration_yaml import write_camera_info
    from houston.sim.datagen import in_gripper_sample
    from houston.sim.datagen_config import DatagenConfig
    from houston.sim.world import SimWorld

    root = tmp_path_factory.mktemp("pair")
    world = SimWorld()
    left, right, _, _, entry = in_gripper_sample(world, np.random.default_rng([5, 1]), DatagenConfig())
    world.close()
    cv2.imwrite(str(root / "L.png"), cv2.cvtColor(left, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(root / "R.png"), cv2.cvtColor(right, cv2.COLOR_RGB2BGR))
    write_camera_info(CameraInfo.from_json(entry["left_info"], "left"), root / "left.yaml")
    write_camera_info(CameraInfo.from_json(entry["right_info"], "right"), root / "right.yaml")
    return root, entry


def estimate_args(root, *extra):
    return [
        "estimate",
        "--left",
        str(root / "L.png"),
        "--right",
        str(root / "R.png"),
        "--left-info",
        str(root / "left.yaml"),
        "--right-info",
        str(root / "right.yaml"),
        *extra,
    ]


def test_estimate_on_a_rendered_pair(pair_on_disk, capsys):
    import json

    import numpy as np

    root, entry = pair_on_disk
    gripper = ",".join(str(v) for v in entry["gripper_left"])
    assert main(estimate_args(root, "--radius", str(entry["radius_m"]), "--gripper", gripper, "--json")) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["found"] is True
    T = np.array(entry["T_left_needle"])
    assert np.linalg.norm(np.array(result["center"]) - T[:3, 3]) < 0.004
    assert result["inliers"] >= 20 and 0 < result["confidence"] <= 1


def test_estimate_bad_input_exits_2(pair_on_disk, tmp_path, capsys):
    import cv2
    import numpy as np

    root, _ = pair_on_disk
    assert main(estimate_args(root, "--radius", "0.0125", "--left-info", str(root / "right.yaml"))) == 2
    assert "baseline" in capsys.readouterr().err
    cv2.imwrite(str(tmp_path / "small.png"), np.zeros((10, 10, 3), np.uint8))
    assert main(estimate_args(root, "--radius", "0.0125", "--right", str(tmp_path / "small.png"))) == 2
    assert "must match" in capsys.readouterr().err
    assert main(estimate_args(root, "--radius", "0.0125", "--left", str(tmp_path / "none.png"))) == 2
    assert "cannot read image" in capsys.readouterr().err
    cv2.imwrite(str(tmp_path / "blank.png"), np.full((240, 320, 3), 128, np.uint8))
    blank = ["--left", str(tmp_path / "blank.png"), "--right", str(tmp_path / "blank.png")]
    assert main(estimate_args(root, "--radius", "0.0125", "--json", *blank)) == 0
    assert '"found": false' in capsys.readouterr().out


@pytest.mark.slow
def test_bench_perception_prints_the_table(capsys):
    bench = ["bench", "perception", "--scenes", "2", "--empty-scenes", "1", "--renderer", "all", "--no-speed"]
    assert main([*bench, "--rectification-scenes", "1"]) == 0
    out = capsys.readouterr().out
    assert "segmentation time per pair" not in out  # tests/server/bench/test_segmentation_speed.py
    for key in ("stereo RGB", "No-Sim-Data", "depth-based", "time per window pair", "time per 1280x720 pair"):
        assert key in out
    assert "rectification check on whole frames" in out and "target: raycast-bench: rectified pairs" in out
    for renderer in ("pybullet", "raycast", "raycast-bench"):
        assert f" {renderer} " in out
    assert main(["bench", "perception", "--renderer", "blender"]) == 2
    assert "renderer" in capsys.readouterr().err
    assert main(["bench", "perception", "--speed-repeats", "0"]) == 2
    assert "speed repeats must be within 1..1000" in capsys.readouterr().err


@pytest.fixture
def damaged(tmp_path):
    """Files that are not what a command expects: an image, random bytes, a run with bad lines."""
    import cv2
    import numpy as np

    from houston.perception.calibration_yaml import write_camera_info
    from houston.sim.world import SimWorld

    image = tmp_path / "l.png"
    cv2.imwrite(str(image), np.zeros((36, 64, 3), np.uint8))
    (tmp_path / "junk.pt").write_bytes(b"hello, not a checkpoint")
    world = SimWorld(SimWorld().bench.with_camera_scale(0.05))
    for side in ("left", "right"):
        write_camera_info(world.cameras[f"stereo_{side}"].info, tmp_path / f"{side}.yaml")
    world.close()
    (tmp_path / "a_file").write_text("")
    run = tmp_path / "run"
    run.mkdir()
    from houston.server.recordings.results import RECORD_FIELDS

    whole = json.dumps(
        dict.fromkeys(RECORD_FIELDS, 0) | {"key": "single/x", "suite": "single", "success": True}
    )
    (run / "results.jsonl").write_bytes(
        b'{"key": "single/y"}\n\x89\xffgarbage\n[1, 2]\n' + whole.encode() + b"\n"
    )
    (run / "run.json").write_text("{not json")
    return tmp_path


def _estimate(d, **files):
    paths = {
        "left": d / "l.png",
        "right": d / "l.png",
        "left-info": d / "left.yaml",
        "right-info": d / "right.yaml",
    }
    paths.update(files)
    return ["estimate", *[f"--{k}={v}" for k, v in paths.items()], "--radius", "0.0125"]


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda d: _estimate(d, **{"right-info": d / "l.png"}),
            "not a camera_info YAML (not text; an image?)",
        ),
        (lambda d: [*_estimate(d), "--weights", str(d / "junk.pt")], "junk.pt: no junk.onnx beside it"),
        (lambda d: ["urdf", "--out", str(d / "missing" / "psm.urdf")], "does not exist"),
        (lambda d: ["eval", "single", "--out", str(d / "a_file")], "is a file; name a folder"),
        (lambda d: ["eval", "report", "--out", str(d / "run")], "run.json is damaged"),
        (lambda d: ["drive", "reset", "--url", "http://127.0.0.1:9", "--timeout-s", "5"], "cannot connect"),
    ],
)
def test_damaged_files_and_unreachable_peers_are_one_line_errors(capsys, damaged, build, message):
    assert main(build(damaged)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and not any("Traceback" in line for line in err), err
    assert len([line for line in err if not line.startswith("WARNING")]) == 1


def test_skipped_damaged_result_lines_are_reported(damaged, caplog):
    import logging

    from houston.server.recordings.results import ResultStore

    caplog.set_level(logging.WARNING, logger="houston.core.records")  # whatever earlier tests set

    assert [r["key"] for r in ResultStore(damaged / "run").records()] == ["single/x"]
    assert "skipped 3 damaged line(s): 1, 2, 3" in caplog.text


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["eval", "single", "--out", "x", "--trials", "abc"], "Error parsing --trials:"),
        (["collect", "--out", "x", "--arms", "PSM3"], "invalid choice 'PSM3' for argument '--arms'"),
        (["keys", "--bogus"], "Unrecognized options: --bogus"),
        (["urdf"], "Missing from houston urdf: --out PATH"),
        (["train"], "missing subcommand: Expected one of {segmentation, grasp}"),
    ],
)
def test_a_usage_error_is_one_line_naming_it(capsys, args, message):
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("houston: error: ") and message in err[0], err
    assert "(see `houston" in err[0]


def test_a_usage_error_not_in_a_box_is_kept_as_its_lines():
    from houston.server.cli import usage_error_line

    assert usage_error_line("\x1b[31musage: houston\x1b[0m\nerror: no\n") == "usage: houston error: no"


@pytest.mark.parametrize(
    "build",
    [
        lambda d: ["datagen", "--out", str(d / "a_file" / "sub")],
        lambda d: ["collect", "--out", str(d / "a_file" / "sub")],
        lambda d: ["eval", "single", "--out", str(d / "a_file" / "sub"), "--trials", "1"],
        lambda d: ["train", "grasp", "--data", str(d), "--out", str(d / "a_file" / "sub")],
        lambda d: ["train", "segmentation", "--data", str(d), "--out", str(d / "a_file" / "w.pt")],
        lambda d: ["snapshot", "--out", str(d / "a_file" / "s.png")],
        lambda d: ["console", "--port", "0", "--demos", str(d / "a_file" / "demos")],
    ],
)
def test_an_out_that_cannot_be_made_is_refused_before_any_work(tmp_path, capsys, build):
    (tmp_path / "a_file").write_text("")
    assert main(build(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(tmp_path / "a_file") in err[0], err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes in read-only folders")
def test_an_out_in_a_read_only_folder_is_refused(tmp_path, capsys):
    (tmp_path / "ro").mkdir(mode=0o555)
    assert main(["urdf", "--out", str(tmp_path / "ro" / "psm.urdf")]) == 2
    assert main(["datagen", "--out", str(tmp_path / "ro" / "data")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert all("no permission to write in" in line for line in err) and len(err) == 2


@pytest.mark.parametrize("command", ["segmentation", "grasp"])
def test_training_from_a_missing_folder_is_refused_and_makes_none(tmp_path, capsys, command):
    data = tmp_path / "missing"
    assert main(["train", command, "--data", str(data), "--out", str(tmp_path / "out")]) == 2
    assert f"--data {data} does not exist" in capsys.readouterr().err
    assert not data.exists()


# A process in which torch and onnx are not there (the base install): a finder that refuses them.
NO_TORCH = """
import sys
class NoTorch:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in ("torch", "onnx"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
sys.meta_path.insert(0, NoTorch())
"""


def _without_torch(*args: str) -> subprocess.CompletedProcess:
    """`houston ARGS` in a process where torch and onnx cannot be imported."""
    code = NO_TORCH + f"from houston.server.cli import main; sys.exit(main({list(args)!r}))"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_estimate_runs_without_torch(pair_on_disk):
    root, entry = pair_on_disk
    done = _without_torch(*estimate_args(root, "--radius", str(entry["radius_m"]), "--json"))
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["found"] is True


@pytest.mark.parametrize(
    "args",
    [
        ("train", "segmentation", "--data", "d", "--out", "w.pt"),
        ("train", "grasp", "--data", "d", "--out", "g"),
        ("export", "onnx", "--weights", "w.pt"),
    ],
)
@pytest.mark.slow
def test_training_and_export_without_torch_say_how_to_install_it(args):
    done = _without_torch(*args)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"houston: error: houston {' '.join(args[:2])} needs torch, onnx (the train extra): "
        'pip install -e ".[train]"'
    ]


@pytest.mark.slow
def test_export_onnx_writes_the_model_and_its_manifest(tmp_path, capsys):
    import shutil

    from houston.perception.onnx_session import sha256_file
    from houston.perception.segnet import Segmenter, shipped_weights

    shutil.copy(shipped_weights(), tmp_path / "w.pt")
    export = ["export", "onnx", "--weights", str(tmp_path / "w.pt"), "--out"]
    assert main([*export, str(tmp_path / "m.onnx")]) == 0
    assert f"wrote {tmp_path / 'm.onnx'} and m.onnx.json" in capsys.readouterr().out
    manifest = json.loads((tmp_path / "m.onnx.json").read_text())
    assert manifest["source_sha256"] == sha256_file(tmp_path / "w.pt")
    Segmenter(tmp_path / "m.onnx")
    assert main([*export, str(tmp_path / "m.bin")]) == 2
    assert "must end in .onnx" in capsys.readouterr().err
