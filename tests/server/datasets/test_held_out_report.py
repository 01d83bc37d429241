"""The registration's verdict on held-out poses: better only at the median pose and on enough
more poses than chance would give (a one-sided sign test), so a few poses cannot write a file
that is no better."""

import math

import numpy as np
import pytest

from houston.perception.joint_fit import HeldOut
from houston.server.datasets.registration import BETTER_P, HeldOutReport, sign_test_p


def _held(errors_mm: list[float]) -> HeldOut:
    e = np.zeros((len(errors_mm), 3))
    e[:, 1] = np.asarray(errors_mm) * 1e-3
    return HeldOut(e, np.tile(np.eye(4), (len(errors_mm), 1, 1)))


def _report(bench_mm: list[float], new_mm: list[float]) -> HeldOutReport:
    return HeldOutReport(_held(bench_mm), _held(new_mm), None, None, None, np.eye(3))


def test_the_sign_test_is_the_binomial_tail():
    assert sign_test_p(15, 15) == pytest.approx(2**-15)
    assert sign_test_p(0, 15) == pytest.approx(1.0)
    assert sign_test_p(11, 15) == pytest.approx(sum(math.comb(15, k) for k in range(11, 16)) / 2**15)
    assert sign_test_p(11, 15) <= BETTER_P < sign_test_p(10, 15)


def test_better_needs_the_median_and_enough_poses():
    bench = [3.0] * 15
    assert _report(bench, [2.0] * 15).better
    # Nearer at the median, but at only 9 of 15 poses: chance.
    few = [1.0] * 9 + [5.0] * 6
    assert np.median(few) < 3.0 and not _report(bench, few).better
    assert _report(bench, [2.0] * 11 + [9.0] * 4).better
    assert not _report(bench, [4.0] * 15).better
    assert "nearer at 11 of 15 poses" in " ".join(
        _report(bench, [2.0] * 11 + [9.0] * 4).lines("stereo/PSM1", None)
    )
