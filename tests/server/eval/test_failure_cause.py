"""Why a failed trial failed: the cause classifier on constructed evidence, its table, the why
report, and the evidence a real failed trial carries."""

import pytest

from houston.server.eval.failure_cause import (
    CAUSES,
    ON_WIRE_M,
    PolicyStep,
    TrialEvidence,
    cause_of,
    cause_table,
)
from houston.server.eval.report.why import why_lines

MM = 1e-3


def _evidence(**fields) -> TrialEvidence:
    base = dict(
        phase="check",
        reason="the receiver does not hold the needle",
        planned=True,
        lost_at_plan=False,
        planned_miss_m=0.5 * MM,
        needed_at_approach_m=(1.5 * MM, 0.2 * MM),
        needed_at_close_m=(1.5 * MM, 0.2 * MM),
        max_correction_m=4 * MM,
    )
    return TrialEvidence(**(base | fields))


@pytest.mark.parametrize(
    ("fields", "cause"),
    [
        (dict(phase="present", planned=False), "lost before the grasp"),
        (dict(lost_at_plan=True), "lost before the grasp"),
        (dict(phase="grasp", reason="receiver refused the approach: no IK"), "approach refused"),
        (dict(planned_miss_m=5 * MM), "presented out of reach"),
        (dict(phase="verify", reason="the receiver missed the wire 3 times"), "retry exhausted"),
        (dict(needed_at_close_m=(0.2 * MM, -0.3 * MM)), "over the wire, not held"),
        (
            dict(needed_before_descent_m=(0.6 * MM, 0.1 * MM), steps=(PolicyStep("x", 0.5 * MM, 1.5 * MM),)),
            "moved off the wire in the descent",
        ),
        (
            dict(needed_before_descent_m=(1.2 * MM, 0.1 * MM), steps=(PolicyStep("x", 0.5 * MM, 1.8 * MM),)),
            "pi_x stopped short",
        ),
        (dict(steps=(PolicyStep("x", -0.5 * MM, 1.5 * MM),)), "pi_x wrong"),
        (dict(steps=(PolicyStep("y", 0.5 * MM, 0.2 * MM),)), "pi_x never stepped"),
        (dict(steps=(PolicyStep("x", 0.5 * MM, 2.0 * MM),)), "pi_x stopped short"),
        (
            dict(steps=(PolicyStep("x", 0.5 * MM, 2.0 * MM), PolicyStep("x", 0.0, 1.5 * MM))),
            "pi_x unsure short of the wire",
        ),
        (dict(steps=(PolicyStep("x", 0.0, 1.5 * MM),)), "pi_x never stepped"),
        (dict(needed_at_close_m=(0.1 * MM, -2.0 * MM)), "pi_y never stepped"),
        (
            dict(needed_at_close_m=(0.1 * MM, -2.0 * MM), steps=(PolicyStep("y", 0.5 * MM, -2.5 * MM),)),
            "pi_y wrong",
        ),
    ],
)
def test_each_cause_from_its_evidence(fields, cause):
    assert cause in CAUSES
    assert cause_of(_evidence(**fields)) == cause


def test_a_step_is_wrong_only_away_from_a_wire_that_is_not_under_the_jaws():
    assert PolicyStep("x", -0.5 * MM, 2 * MM).wrong
    assert not PolicyStep("x", 0.5 * MM, 2 * MM).wrong
    assert not PolicyStep("x", -0.5 * MM, 0.9 * ON_WIRE_M).wrong  # within the jaws: no way is wrong


def test_evidence_survives_json_and_reads_as_a_chain():
    e = _evidence(
        steps=(PolicyStep("x", -0.5 * MM, 1.5 * MM),), checks=("empty",), arm_error_m=(0.1 * MM, 2 * MM, 0.0)
    )
    again = TrialEvidence.from_json(e.to_json())
    assert again == e
    text = "\n".join(e.lines())
    assert "x-!(+1.5)" in text and "y +2.00" in text and "check 1: empty" in text


def test_the_why_report_counts_causes_per_method_and_direction():
    wrong = _evidence(steps=(PolicyStep("x", -0.5 * MM, 1.5 * MM),)).to_json()
    lost = _evidence(phase="present", planned=False).to_json()
    records = [
        {"key": "a", "method": "houston", "giver": "PSM1", "success": False, "evidence": wrong},
        {"key": "b", "method": "houston", "giver": "PSM2", "success": False, "evidence": wrong},
        {"key": "c", "method": "houston", "giver": "PSM2", "success": False, "evidence": lost},
        {"key": "d", "method": "houston", "giver": "PSM2", "success": True},
        {"key": "e", "method": "open_loop", "giver": "PSM2", "success": False},
        {
            "key": "f",
            "method": "houston",
            "suite": "multi",
            "giver": "PSM1",
            "success": False,
            "evidence": lost,
        },
    ]
    lines = why_lines(records)
    assert "houston (multi): 1 failed trials by cause and direction" in lines  # apart from the singles'
    assert "houston: 3 failed trials by cause and direction" in lines
    assert "a (-): pi_x wrong" in lines
    assert "| pi_x wrong | 1 | 1 | 2 |" in lines and "| lost before the grasp | 0 | 1 | 1 |" in lines
    assert "| all | 1 | 2 | 3 |" in lines
    assert any("open_loop: 1 failed trials recorded without evidence" in line for line in lines)
    assert cause_table([("PSM1 -> PSM2", "pi_y wrong")]).lines()[-1] == "| all | 1 | 1 |"


@pytest.mark.slow
def test_a_failed_trial_carries_its_evidence_and_cause():
    """Open Loop in configuration 4 (PSM1 giving) misses along y in the simulator: the scorer's
    evidence says the arm's own error left the jaws off the wire and nothing corrected it."""
    from houston.server.eval.trial import run_trial
    from houston.sim.world import SimWorld

    world = SimWorld()
    try:
        outcome = run_trial(world, 4, "PSM1", "open_loop")
    finally:
        world.close()
    assert not outcome.success and outcome.evidence is not None
    evidence = TrialEvidence.from_json(outcome.evidence)
    assert outcome.cause == cause_of(evidence) == "pi_y never stepped"
    assert evidence.planned and evidence.steps == () and evidence.arm_error_m is not None
    # Nothing stepped: only the descent moved the jaws against the wire (the arm's error changes
    # with its configuration by up to a millimetre over it; docs/eval/why).
    assert evidence.needed_at_close_m == pytest.approx(evidence.needed_at_approach_m, abs=1e-3)
    assert abs(evidence.needed_at_close_m[1]) >= ON_WIRE_M
