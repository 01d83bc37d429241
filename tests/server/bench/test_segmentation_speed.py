"""The segmentation speed table: every variant x pair x condition, agreement with the
reference, the target lines, the CPU hog, and the optional backends left out with a note."""

import sys

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.server.bench.segmentation_speed import (
    AGREEMENT_MIN,
    BESIDE_HOG,
    HD_PAIR,
    IDLE,
    REFERENCE,
    TWO_K_PAIR,
    WINDOW_PAIR,
    SpeedConfig,
    SpeedResult,
    bench_segmentation_speed,
    speed_pairs,
    speed_variants,
)

RNG = np.random.default_rng(0)


def _pair(h, w):
    return tuple(RNG.integers(0, 256, (h, w, 3), dtype=np.uint8) for _ in range(2))


SMALL_PAIRS = {WINDOW_PAIR: _pair(12, 16), HD_PAIR: _pair(24, 32)}


def _bright(left, right):
    return left[..., 0] > 128, right[..., 0] > 128


def _nothing(left, right):
    return np.zeros(left.shape[:2], bool), np.zeros(right.shape[:2], bool)


def test_the_table_has_a_row_per_variant_and_pair_and_a_line_per_target_and_condition():
    variants = {"bright": _bright, "nothing": _nothing}
    result = bench_segmentation_speed(variants, SMALL_PAIRS, SpeedConfig(repeats=2), notes=("x left out",))
    assert result.conditions == (IDLE, BESIDE_HOG) and result.sizes == (WINDOW_PAIR, HD_PAIR)
    for name in variants:
        for size in SMALL_PAIRS:
            assert set(result.ms[name][size]) == {IDLE, BESIDE_HOG}
            assert all(ms >= 0 for ms in result.ms[name][size].values())
    assert result.agreement["bright"] == {WINDOW_PAIR: 1.0, HD_PAIR: 1.0}
    assert result.agreement["nothing"][WINDOW_PAIR] == 0.0
    text = result.lines()
    assert sum(line.startswith("bright") for line in text) == 1
    assert sum(WINDOW_PAIR in line and "target" not in line for line in text) == 2
    targets = [line for line in text if line.startswith("target")]
    assert len(targets) == 4  # window and 1280x720, idle and beside the hog
    assert all("fastest: bright" in line for line in targets)
    assert text[-1] == "note: x left out" and "load average" in text[0]


def test_without_the_hog_only_idle_is_timed():
    result = bench_segmentation_speed({"bright": _bright}, SMALL_PAIRS, SpeedConfig(repeats=1, hog=False))
    assert result.conditions == (IDLE,) and len(result.target_lines()) == 2


def _result(ms_window, ms_hd, agreement=1.0):
    ms = {
        "fast": {
            WINDOW_PAIR: {IDLE: ms_window, BESIDE_HOG: 2 * ms_window},
            HD_PAIR: {IDLE: ms_hd, BESIDE_HOG: 90.0},
        },
        "ref": {WINDOW_PAIR: {IDLE: 50.0, BESIDE_HOG: 80.0}, HD_PAIR: {IDLE: 900.0, BESIDE_HOG: 1500.0}},
    }
    agree = {"fast": {WINDOW_PAIR: agreement, HD_PAIR: agreement}, "ref": {WINDOW_PAIR: 1.0, HD_PAIR: 1.0}}
    return SpeedResult(
        ms, agree, (), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0), 3, (WINDOW_PAIR, HD_PAIR), (IDLE, BESIDE_HOG)
    )


def test_targets_say_met_or_missed_by_how_much_and_beside_the_hog_allow_twice_the_time():
    lines = _result(8.0, 66.0).target_lines()
    assert lines[0] == "target window pair <= 10 ms idle: met (fastest: fast, 8.0 ms)"
    assert lines[1] == "target window pair <= 20 ms beside a CPU hog: met (fastest: fast, 16.0 ms)"
    assert lines[2].startswith("target 1280x720 pair <= 33 ms idle: missed by 2.0x")
    assert lines[3].startswith("target 1280x720 pair <= 66 ms beside a CPU hog: missed by 1.4x")


def test_a_variant_whose_masks_disagree_does_not_count_for_the_targets():
    result = _result(1.0, 1.0, agreement=AGREEMENT_MIN - 0.01)
    assert result.best(WINDOW_PAIR, IDLE) == ("ref", 50.0)
    assert "missed" in result.target_lines()[0] and "fastest: ref" in result.target_lines()[0]


def test_speed_pairs_are_the_window_the_1280x720_and_the_2k_pair():
    window, full = _pair(192, 256), _pair(360, 640)
    pairs = speed_pairs(window, full)
    assert list(pairs) == [WINDOW_PAIR, HD_PAIR, TWO_K_PAIR]
    assert pairs[HD_PAIR][0].shape == (720, 1280, 3) and pairs[TWO_K_PAIR][1].shape == (1242, 2208, 3)
    assert pairs[WINDOW_PAIR][0] is window[0]


@pytest.mark.parametrize("repeats, threads", [(0, 2), (1001, 2), (3, 0), (3, 65)])
def test_speed_config_out_of_range_is_refused(repeats, threads):
    with pytest.raises(ConfigError, match="repeats" if threads == 2 else "threads"):
        SpeedConfig(repeats=repeats, threads=threads)


@pytest.mark.slow
def test_variants_on_the_shipped_weights_left_out_backends_noted(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "openvino", None)  # import openvino now fails
    calibration = [*_pair(48, 64)]
    variants, notes = speed_variants(None, SpeedConfig(threads=2), calibration, tmp_path)
    names = list(variants)
    assert names[0] == REFERENCE
    assert any(n.startswith("torch") for n in names) and any("int8" in n for n in names)
    assert any(n.startswith("coarse-to-fine") for n in names)
    assert not any("OpenVINO" in n for n in names) and any(
        n.startswith("OpenVINO row left out") for n in notes
    )
    result = bench_segmentation_speed(
        variants, {WINDOW_PAIR: _pair(48, 64)}, SpeedConfig(repeats=1, hog=False)
    )
    for name in names[1:]:
        if name.startswith(("onnxruntime fp32", "torch")):
            assert result.agreement[name][WINDOW_PAIR] == pytest.approx(1.0, abs=0.02), name
    monkeypatch.setitem(sys.modules, "torch", None)
    without_torch, notes = speed_variants(None, SpeedConfig(threads=1), calibration, tmp_path)
    assert not any(n.startswith("torch") for n in without_torch)
    assert sum(n.startswith("onnxruntime fp32") for n in without_torch) == 1  # one thread: the reference
    assert any(n.startswith("torch row left out") for n in notes)
