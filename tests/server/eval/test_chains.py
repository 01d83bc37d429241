"""Why a chain ends: each handover of a chain paired with the in-hand pose it started from."""

from houston.server.eval.report.chains import chain_lines, chain_starts
from houston.server.eval.report.why import failed_giver, why_lines


def pose(off, tilt=0.0, arc=0.0, depth=6.0):
    return {
        "arc_mm": 20.0,
        "depth_mm": depth,
        "tilt_deg": tilt,
        "config_id": 3,
        "off_start_deg": off,
        "off_start_arc_mm": arc,
    }


CHAINS = [
    # Three handovers done, the fourth failed, from a needle the third grasp left 40 deg off.
    {
        "suite": "multi",
        "method": "houston",
        "key": "multi/a",
        "handovers": 3,
        "success": False,
        "cause": "pi_x wrong",
        "giver": "PSM1",
        "in_hand": [pose(2.0), pose(5.0, arc=-1.5), pose(40.0, tilt=30.0)],
    },
    # Fifty in a row: nothing failed, the last pose started nothing.
    {
        "suite": "multi",
        "method": "houston",
        "key": "multi/b",
        "handovers": 2,
        "success": True,
        "giver": "PSM2",
        "in_hand": [pose(3.0), pose(4.0)],
    },
    # Failed at once: the first handover, from a start configuration.
    {
        "suite": "multi",
        "method": "houston",
        "key": "multi/c",
        "handovers": 0,
        "success": False,
        "cause": "pi_y wrong",
        "giver": "PSM1",
        "in_hand": [],
    },
    {
        "suite": "single",
        "method": "houston",
        "key": "single/x",
        "handovers": 1,
        "success": True,
        "giver": "PSM1",
        "in_hand": [pose(90.0)],
    },
    {
        "suite": "multi",
        "method": "houston",
        "key": "multi/old",
        "handovers": 4,
        "success": False,
        "giver": "PSM1",
    },
]


def test_each_handover_is_paired_with_the_pose_the_grasp_before_it_left():
    starts = chain_starts(CHAINS)
    by_key = {(s.key, s.index): s for s in starts}
    assert len(starts) == 4 + 2 + 1  # single trials and chains recorded without poses are not counted
    assert by_key[("multi/a", 1)].start is None and by_key[("multi/a", 1)].success
    assert by_key[("multi/a", 2)].start["off_start_deg"] == 2.0
    end = by_key[("multi/a", 4)]
    assert not end.success and end.start["off_start_deg"] == 40.0 and end.cause == "pi_x wrong"
    assert [by_key[("multi/a", k)].giver for k in (1, 2, 3, 4)] == ["PSM1", "PSM2", "PSM1", "PSM2"]
    assert all(s.success for s in starts if s.key == "multi/b")
    assert not by_key[("multi/c", 1)].success and by_key[("multi/c", 1)].start is None


def test_the_table_sets_the_failed_handovers_starts_beside_the_successful_ones():
    lines = chain_lines(CHAINS)
    row = next(line for line in lines if line.startswith("| 2+, failed"))
    assert row.split(" | ")[1] == "1" and row.split(" | ")[2].startswith("40.0")
    ok = next(line for line in lines if line.startswith("| 2+, succeeded"))
    assert ok.split(" | ")[1] == "3"  # multi/a's 2nd and 3rd, multi/b's 2nd
    assert any(
        "`multi/a` handover 4, PSM2 giving (pi_x wrong): started from off_start_deg 40.0" in line
        for line in lines
    )
    assert any(
        "`multi/c` handover 1, PSM1 giving (pi_y wrong): started from a start configuration" in line
        for line in lines
    )


def test_a_chains_failure_is_counted_in_the_direction_of_the_handover_that_failed():
    assert failed_giver(CHAINS[0]) == "PSM2"  # multi/a: PSM1 gave first, 3 handovers done
    assert failed_giver(CHAINS[2]) == "PSM1"  # multi/c: PSM1 gave first and failed
    assert failed_giver(CHAINS[3]) == "PSM2"  # a single handover done: whoever gives next


def test_why_says_why_chains_ended_only_where_there_are_chains():
    assert "Why the chains ended" in why_lines(CHAINS, verbose=False)
    assert "Why the chains ended" not in why_lines([CHAINS[3]], verbose=False)
    assert chain_lines([CHAINS[4]])[0].startswith("no chains with in-hand poses")
