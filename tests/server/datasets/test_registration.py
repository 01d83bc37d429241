"""The registration on the simulator from a bench file 5 mm and 3 deg wrong in the arm's base
and the stereo camera's pose (the short version: one arm, 8 poses, cable error off): the arm's
base in the camera within a millimetre and a fifth of a degree of the truth, the new bench file
saying so, and `houston calibrate` refusing a fit above its residual bound without writing."""

from importlib import resources

import numpy as np
import pytest

from houston.control.calibrate import CalibrationConfig
from houston.core.bench import load_bench_config
from houston.core.bench_poses import with_poses
from houston.core.transforms import inv_T, make_T, rotation_angle, so3_exp
from houston.server.cli import main
from houston.server.datasets.registration import register_in_simulator

SHIPPED = resources.files("houston.core").joinpath("bench.toml").read_text()
pytestmark = pytest.mark.slow  # each registers an arm in the simulator: 5-12 s


def _wrong(T: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """T moved 5 mm and turned 3 deg (about `axis`)."""
    unit = axis / np.linalg.norm(axis)
    return make_T(so3_exp(np.radians(3.0) * unit), 0.005 * unit) @ T


def test_a_wrong_bench_file_is_mended(tmp_path):
    shipped = load_bench_config()
    wrong = tmp_path / "wrong.toml"
    wrong.write_text(
        with_poses(
            SHIPPED,
            {"PSM1": _wrong(shipped.arm("PSM1").T_world_base, np.array([1.0, -2.0, 0.5]))},
            {"stereo": _wrong(shipped.stereo.T_world_camera, np.array([-0.5, 1.0, 2.0]))},
        )
    )
    result = register_in_simulator(("PSM1",), wrong, None, 0.0, CalibrationConfig(poses=8))
    d = inv_T(result.truth["stereo/PSM1"]) @ result.after["stereo/PSM1"]
    assert 1e3 * np.linalg.norm(d[:3, 3]) < 1.0
    assert np.degrees(rotation_angle(np.eye(3), d[:3, :3])) < 0.2
    before = inv_T(result.truth["stereo/PSM1"]) @ result.before["stereo/PSM1"]
    assert 1e3 * np.linalg.norm(before[:3, 3]) > 5.0  # it was wrong to begin with
    mended = tmp_path / "mended.toml"
    mended.write_text(result.bench_text)
    new, old = load_bench_config(mended), load_bench_config(wrong)
    seen = inv_T(new.stereo.T_world_camera) @ new.arm("PSM1").T_world_base
    np.testing.assert_allclose(seen, result.after["stereo/PSM1"], atol=1e-7)
    assert new.arm("PSM2") == old.arm("PSM2") and new.stereo == old.stereo  # only PSM1's base moved
    assert any("against the simulator's truth" in line for line in result.lines())


def test_a_fit_above_the_bound_is_refused_and_nothing_written(tmp_path, capsys):
    out = tmp_path / "bench.toml"
    code = main(
        [
            "calibrate",
            "--out",
            str(out),
            "--arm",
            "PSM2",
            "--poses",
            "6",
            "--cable-scale",
            "0",
            "--max-rms-mm",
            "0.1",
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert "above --max-rms-mm 0.1" in err and "Traceback" not in err


def test_the_overhead_camera_is_registered_from_its_pixels(tmp_path):
    result = register_in_simulator(
        ("PSM2",), None, None, 0.0, CalibrationConfig(poses=8), cameras=("overhead",)
    )
    d = inv_T(result.truth["overhead/PSM2"]) @ result.after["overhead/PSM2"]
    assert 1e3 * np.linalg.norm(d[:3, 3]) < 1.0
    assert np.degrees(rotation_angle(np.eye(3), d[:3, :3])) < 0.2
    written = tmp_path / "bench.toml"
    written.write_text(result.bench_text)
    new, old = load_bench_config(written), load_bench_config()
    assert new.arms == old.arms and new.stereo == old.stereo  # only the overhead camera moved
    seen = inv_T(new.overhead.T_world_camera) @ new.arm("PSM2").T_world_base
    np.testing.assert_allclose(seen, result.after["overhead/PSM2"], atol=1e-7)


def test_a_registration_no_better_than_the_bench_file_is_not_written(tmp_path, capsys):
    """Issue 41's case: the shipped (right) bench file, the cable error on, a few poses: the
    refitted base puts the plate farther off on held-out poses than the bench file does."""
    out = tmp_path / "bench.toml"
    args = ["calibrate", "--out", str(out), "--arm", "PSM2", "--poses", "8"]
    assert main(args) == 2 and not out.exists()
    captured = capsys.readouterr()
    assert "the new file is NOT better than the bench file" in captured.out
    assert "not better than the bench file in use" in captured.err and "Traceback" not in captured.err
    assert main([*args, "--write-worse"]) == 0 and out.exists()


def test_the_joint_correction_is_fitted_and_written_beside_the_bench_file(tmp_path, capsys):
    from houston.core.joint_correction import JointCorrections, correction_path_beside

    out = tmp_path / "lab.toml"
    code = main(
        [
            "calibrate",
            "--out",
            str(out),
            "--arm",
            "PSM1",
            "--correction",
            "--correction-poses",
            "30",
            "--correction-degrees",
            "1",
            "--correction-ridges",
            "1e-3",
            "--keep-bases",
            "--write-worse",
        ]
    )
    text = capsys.readouterr().out
    assert code == 0, text
    written = JointCorrections.load(correction_path_beside(out))
    psm1 = written.arms["PSM1"]
    assert psm1.degree == 1 and set(written.arms) == {"PSM1"}
    # The bases held: the correction belongs to the bench file as it was.
    np.testing.assert_allclose(psm1.T_world_base, load_bench_config(out).arm("PSM1").T_world_base, atol=1e-9)
    np.testing.assert_allclose(psm1.T_world_base, load_bench_config().arm("PSM1").T_world_base, atol=1e-9)
    assert {"median", "p90", "x", "y", "z", "bench_file_median"} <= set(psm1.held_out_mm)
    assert "with the correction (degree 1, ridge 0.001)" in text
    assert "the jaws' grip point on the same poses" in text
