"""`houston bench registration`: the drawn bench files are as wrong as it says, and a file's
outcome keeps the promise only when it is not written or closer for every arm."""

import tomllib

import numpy as np
import pytest

from houston.core.bench import ARM_NAMES, load_bench_config, parse_bench_config
from houston.core.transforms import rotation_angle
from houston.server.bench.registration import (
    SHIFT_MM,
    TURN_DEG,
    FileOutcome,
    bench_registration,
    wrong_bench_text,
)


def test_a_drawn_bench_file_is_wrong_by_the_stated_amounts_in_each_pose():
    shipped = load_bench_config()
    for seed in range(5):
        wrong = parse_bench_config(tomllib.loads(wrong_bench_text(seed)))
        poses = [(shipped.arm(a).T_world_base, wrong.arm(a).T_world_base) for a in ARM_NAMES]
        poses.append((shipped.stereo.T_world_camera, wrong.stereo.T_world_camera))
        for right, moved in poses:
            # moved = make_T(R, shift) @ right: the turn R and the shift it says.
            R = moved[:3, :3] @ right[:3, :3].T
            shift_mm = 1e3 * np.linalg.norm(moved[:3, 3] - R @ right[:3, 3])
            assert SHIFT_MM[0] - 1e-6 <= shift_mm <= SHIFT_MM[1] + 1e-6
            assert TURN_DEG[0] - 1e-6 <= np.degrees(rotation_angle(np.eye(3), R)) <= TURN_DEG[1] + 1e-6
    assert wrong_bench_text(0) == wrong_bench_text(0) != wrong_bench_text(1)


def test_a_file_keeps_the_promise_when_not_written_or_closer_for_every_arm():
    given = {"PSM1": 4.0, "PSM2": 3.0}
    closer = FileOutcome(0, True, given, {"PSM1": 1.0, "PSM2": 2.0}, given, given)
    one_farther = FileOutcome(1, True, given, {"PSM1": 1.0, "PSM2": 3.5}, given, given)
    refused = FileOutcome(2, False, given, {"PSM1": 9.0, "PSM2": 9.0}, given, given)
    assert closer.kept_promise and not one_farther.kept_promise and refused.kept_promise


@pytest.mark.slow
def test_the_bench_registers_a_drawn_file_and_says_the_target(tmp_path):
    result = bench_registration(1, 6, tmp_path)
    lines = result.lines()
    assert lines[0].startswith("file 0: ") and "PSM1" in lines[0] and "PSM2" in lines[0]
    assert lines[-1].startswith("target: every file written puts the jaws closer") and "of 1" in lines[-1]
    assert "the mount:" in lines[0]
    assert (tmp_path / "wrong_0.toml").is_file()
