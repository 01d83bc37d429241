"""The rectification bench counts what the check does on whole frames: the rectified pairs pass,
their swapped and off-row copies are refused, and the targets say so."""

from houston.server.bench.rectification import (
    ROW_FAULT_PX,
    RectificationCounts,
    bench_rectification,
    rectification_lines,
)
from houston.sim.world import SimWorld


def test_two_pybullet_scenes_pass_and_their_faulty_copies_are_refused():
    world = SimWorld(SimWorld().bench.with_camera_scale(0.5))
    (counts,) = bench_rectification(world, ("pybullet",), scenes=2, progress=False)
    world.close()
    assert (counts.pairs, counts.refused, counts.swapped_refused, counts.rows_refused) == (2, 0, 2, 2)
    assert all(t.met for t in counts.targets())


def test_the_targets_are_missed_by_a_false_refusal_or_a_fault_let_through():
    good = RectificationCounts("x", 10, 0, 1, 10, 10)
    assert [t.met for t in good.targets()] == [True, True, True]
    assert [t.met for t in RectificationCounts("x", 10, 1, 0, 10, 10).targets()] == [False, True, True]
    assert [t.met for t in RectificationCounts("x", 10, 0, 0, 10, 9, 0, 1).targets()] == [True, False, True]
    assert [t.met for t in RectificationCounts("x", 10, 0, 0, 10, 9).targets()] == [True, False, False]
    lines = rectification_lines([good])
    assert (
        f"rows+{ROW_FAULT_PX}" in lines[1]
        and "warned" in lines[2]
        and lines[-1].startswith("target: x: faulty pairs")
    )
