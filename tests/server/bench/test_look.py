"""`houston bench look`: the same trials in each look, the target held per load against the
first look; the figures' arithmetic, and one short run's rows."""

import pytest

from houston.server.bench.look import WALL_RATIO_TARGET, LookBenchResult, LookTimes, bench_look
from houston.sim.look import LAB_A, Look


def _times(look: Look, hogs: int, wall: float) -> LookTimes:
    return LookTimes(look, hogs, (wall, wall * 1.5), (30, 40), (0.2, 0.3), 2)


def test_each_look_is_held_to_the_first_at_its_own_load():
    result = LookBenchResult(
        (
            _times(Look(), 0, 1.0),
            _times(LAB_A, 0, WALL_RATIO_TARGET * 0.9),
            _times(Look(), 2, 1.0),
            _times(LAB_A, 2, WALL_RATIO_TARGET * 1.1),
        )
    )
    idle, loaded = result.targets()
    assert idle.met and not loaded.met
    assert "(0 hogs)" in idle.what and "(2 hogs)" in loaded.what
    lines = result.lines()
    assert lines[-1].endswith("missed") and lines[-2].endswith("met")
    assert f"{1e3 * 0.5 / 70:9.1f}" in lines[1]  # ms per read: draw time over reads


@pytest.mark.slow
def test_a_short_run_times_every_trial_in_both_looks():
    result = bench_look((Look(), LAB_A), (6,), "open_loop", 0, 0)
    assert [r.look for r in result.rows] == [Look(), LAB_A]
    for row in result.rows:
        assert len(row.wall_s) == 2 and all(n > 0 for n in row.reads)
        assert 0 < sum(row.draw_s) < sum(row.wall_s)
    assert len(result.targets()) == 1
