"""The handover loop from perception (Open Loop grasp), judged against ground truth."""

import numpy as np
import pytest

from houston.control.grasp_approach import approach_candidates
from houston.control.handover_config import HandoverConfig, VerifyConfig
from houston.control.methods import build_controller
from houston.core.errors import ConfigError
from houston.core.transforms import make_T, rot_z
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def bench(gentle_sim_options):
    world = SimWorld(options=gentle_sim_options)
    events = []
    controller = build_controller(sim_rig(world), "open_loop", world.needle.radius_m, on_event=events.append)
    yield world, controller, events
    world.close()


@pytest.mark.slow
@pytest.mark.parametrize("config_id", [5, 15])
def test_a_handover_from_perception_and_its_verdict_agree_with_ground_truth(bench, config_id):
    world, controller, events = bench
    world.reset(config_id, seed=config_id)
    events.clear()
    result = controller.handover("PSM1")
    assert result.success == (tuple(world.holders) == ("PSM2",))
    assert result.success
    phases = [e.phase for e in events]
    for phase in ("acquire", "position", "grasp", "release", "check"):
        assert phase in phases
    assert phases.index("acquire") < phases.index("grasp") < phases.index("release") < phases.index("check")


@pytest.mark.slow
def test_roles_swap_between_handovers(bench):
    world, controller, _ = bench
    world.reset(3, seed=3)
    results = controller.run("PSM1", n_max=2)
    assert results[0].receiver == "PSM2"
    if results[0].success and len(results) > 1:
        assert results[1].giver == "PSM2" and results[1].receiver == "PSM1"


@pytest.mark.slow
def test_the_phases_one_by_one_do_what_the_full_handover_does(bench):
    world, controller, _ = bench
    world.reset(5, seed=5)
    full = controller.handover("PSM1")
    holders = tuple(world.holders)
    world.reset(5, seed=5)
    results = [controller.phase(name, "PSM1") for name in ("acquire", "present", "position", "grasp")]
    assert [r.success for r in results] == [True] * 4 and full.success
    assert tuple(world.holders) == holders == ("PSM2",)


def test_an_unknown_phase_is_refused(bench):
    _, controller, _ = bench
    with pytest.raises(ConfigError, match="unknown phase"):
        controller.phase("dance", "PSM1")


class _SidestepCorrection:
    """Moves the receiver's jaws well off the wire before the descent: a sure miss."""

    on_step = None

    def refine(self, receiver):
        pass

    def correct(self, receiver):
        from houston.control.demos import translate

        translate(receiver, 0.015 * receiver.measured_cp()[:3, 1])


@pytest.mark.slow
def test_a_missed_grasp_is_caught_by_the_hold_check():
    world = SimWorld()
    try:
        controller = build_controller(
            sim_rig(world), "open_loop", world.needle.radius_m, correction=_SidestepCorrection()
        )
        world.reset(5, seed=5)
        result = controller.handover("PSM1")
        assert "PSM2" not in world.holders
        assert not result.success and result.phase == "check"
    finally:
        world.close()


def test_approach_candidates_keep_the_grip_point_and_turn_about_the_approach():
    T_grasp = make_T(rot_z(0.3), np.array([0.01, -0.02, 0.05]))
    candidates = approach_candidates(T_grasp, np.deg2rad(10.0), 2)
    assert len(candidates) == 10
    np.testing.assert_allclose(candidates[0], T_grasp)
    np.testing.assert_allclose(candidates[1], T_grasp @ make_T(rot_z(np.pi)), atol=1e-12)
    turns = []
    for T in candidates:
        np.testing.assert_allclose(T[:3, 3], T_grasp[:3, 3])  # the same point, the same approach
        np.testing.assert_allclose(T[:3, 2], T_grasp[:3, 2], atol=1e-12)
        x0, x = T_grasp[:3, 0], T[:3, 0]
        turns.append(np.arctan2(np.cross(x0, x) @ T_grasp[:3, 2], x0 @ x))
    assert sorted(np.round(np.rad2deg(np.abs(turns)), 6)) == [0, 10, 10, 20, 20, 160, 160, 170, 170, 180]
    with pytest.raises(ConfigError, match="approach_yaw_steps"):
        HandoverConfig(approach_yaw_steps=9)


def test_tilted_approach_candidates_keep_the_grip_point_and_the_wire_across_the_jaws():
    from houston.core.tool import LND_JAW

    T_grasp = make_T(rot_z(0.3), np.array([0.01, -0.02, 0.05]))
    grip = (T_grasp @ np.array([0.0, 0.0, LND_JAW.grip_depth_m, 1.0]))[:3]
    candidates = approach_candidates(T_grasp, np.deg2rad(10.0), 2, np.deg2rad(10.0), 2)
    assert len(candidates) == 50
    for T in candidates[:10]:  # untilted first, as without tilts
        np.testing.assert_allclose(T[:3, 2], T_grasp[:3, 2], atol=1e-12)
    tilts = set()
    for T in candidates:
        np.testing.assert_allclose(
            (T @ np.array([0.0, 0.0, LND_JAW.grip_depth_m, 1.0]))[:3], grip, atol=1e-12
        )
        # The wire (T_grasp's x) stays square to the approach: tilted about it, not across it.
        assert abs(T[:3, 2] @ T_grasp[:3, 0]) < 1e-12
        tilts.add(round(float(np.rad2deg(np.arccos(np.clip(T[:3, 2] @ T_grasp[:3, 2], -1, 1)))), 6))
    assert tilts == {0.0, 10.0, 20.0}
    with pytest.raises(ConfigError, match="approach_tilt_steps"):
        HandoverConfig(approach_tilt_steps=5)


class _MissFirst:
    """Sidesteps `off_m` across the jaws (tool y) on the first `misses` corrections only, then
    does nothing; counts the times it was asked."""

    on_step = None

    def refine(self, receiver):
        pass

    def __init__(self, misses, off_m=0.015):
        self.misses, self.off_m, self.calls = misses, off_m, 0

    def correct(self, receiver):
        from houston.control.demos import translate

        self.calls += 1
        if self.misses > 0:
            self.misses -= 1
            translate(receiver, self.off_m * receiver.measured_cp()[:3, 1])


class _OffThenBack:
    """A stand-in for policies that see the wire beside the open jaws: the first correction
    steps the jaws `off_m` across the wire (tool y, across the jaws: a sure miss); the second
    refine (the look in place after that miss; the first follows the first descent) steps them
    `back_m` back toward where they came from; every other call does nothing."""

    on_step = None

    def __init__(self, off_m, back_m):
        self.off_m, self.back_m, self.corrections, self.refines, self.y0 = off_m, back_m, 0, 0, None

    def correct(self, receiver):
        from houston.control.demos import translate

        self.corrections += 1
        if self.corrections == 1:
            self.y0 = receiver.measured_cp()[:3, 1].copy()
            translate(receiver, self.off_m * self.y0)

    def refine(self, receiver):
        from houston.control.demos import translate

        self.refines += 1
        if self.refines == 2:
            translate(receiver, -self.back_m * self.y0)


def _verified_run(world, correction, config_id=5, verify=None):
    events = []
    controller = build_controller(
        sim_rig(world),
        "houston_verified",
        world.needle.radius_m,
        config=HandoverConfig(verify=verify or VerifyConfig()),
        correction=correction,
        on_event=events.append,
    )
    world.reset(config_id, seed=config_id)
    holders_seen = []
    original = world.step

    def step(n=1):
        original(n)
        holders_seen.append(tuple(world.holders))

    world.step = step
    try:
        result = controller.handover("PSM1")
    finally:
        del world.step
    return result, events, holders_seen


@pytest.mark.slow
def test_a_verified_grasp_searches_across_the_wire_from_its_miss_while_the_giver_holds(gentle_sim_options):
    """6 mm off the wire: a miss; the search goes 3 mm either side of where the jaws closed
    (without the look here), one of which is 3 mm from the wire, close enough, and never asks the
    correction again (its answer was the miss)."""
    world = SimWorld(options=gentle_sim_options)
    try:
        correction = _MissFirst(1, off_m=0.006)
        result, events, holders_seen = _verified_run(
            world, correction, verify=VerifyConfig(reopen_in_place=False)
        )
        verdicts = [e for e in events if e.phase == "verify"]
        assert len(verdicts) in (2, 3) and "empty" in verdicts[0].text
        assert "stopped on the wire" in verdicts[-1].text
        assert [e.iteration for e in verdicts] == list(range(len(verdicts)))
        assert result.success and tuple(world.holders) == ("PSM2",)
        assert all(holders_seen), "the needle was dropped during a verified retry"
        assert correction.calls == 1 and not any(e.phase == "look" for e in events)
        closes = [i for i, e in enumerate(events) if e.phase == "close"]
        release = next(i for i, e in enumerate(events) if e.phase == "release")
        assert len(closes) == len(verdicts) and release > closes[-1]
    finally:
        world.close()


@pytest.mark.slow
def test_a_verified_grasp_that_keeps_missing_gives_up_with_the_giver_holding(gentle_sim_options):
    world = SimWorld(options=gentle_sim_options)
    try:
        correction = _MissFirst(99)
        result, events, holders_seen = _verified_run(world, correction)
        assert not result.success and result.phase == "verify"
        assert tuple(world.holders) == ("PSM1",) and all(holders_seen)
        # The first close, the look, two searches and one close planned afresh.
        assert len([e for e in events if e.phase == "close"]) == VerifyConfig().max_closes == 5
        assert correction.calls == 2  # the policies asked again only by the fresh attempt
        assert not any(e.phase == "release" for e in events)
    finally:
        world.close()


@pytest.mark.slow
def test_after_a_close_on_nothing_the_retry_looks_where_the_jaws_are_and_closes_there(gentle_sim_options):
    world = SimWorld(options=gentle_sim_options)
    try:
        result, events, holders_seen = _verified_run(world, _OffThenBack(0.006, 0.006))
        verdicts = [e.text for e in events if e.phase == "verify"]
        assert len(verdicts) == 2 and "empty" in verdicts[0] and "stopped on the wire" in verdicts[1]
        assert result.success and tuple(world.holders) == ("PSM2",) and all(holders_seen)
        phases = [e.phase for e in events]
        first_close, look = phases.index("close"), phases.index("look")
        # No second approach, no lift: the jaws opened where they missed and closed again there.
        between = [e for e in events[first_close:] if e.phase == "grasp" and e.text == "approach"]
        assert first_close < look < len(phases) - 1 - phases[::-1].index("close") and not between
    finally:
        world.close()


@pytest.mark.slow
def test_the_retries_after_the_look_go_to_the_side_it_moved_toward(gentle_sim_options):
    """8 mm off, the look brings the jaws 2 mm back (still off the wire); the next close backs
    off and goes down 3 mm further that way from where the look closed, without the correction."""
    world = SimWorld(options=gentle_sim_options)
    try:
        correction = _OffThenBack(0.008, 0.002)
        _, events, _ = _verified_run(world, correction)
        verdicts = [e.text for e in events if e.phase == "verify"]
        assert len(verdicts) >= 3 and "empty" in verdicts[0] and "empty" in verdicts[1]
        approaches = [e.T_world_target[:3, 3] for e in events if e.phase == "grasp" and e.text == "approach"]
        toward = -correction.y0  # the look moved the jaws this way
        first, third = approaches[0], approaches[1]  # the first close's approach, the third's
        assert (third - first) @ toward == pytest.approx(-0.008 + 0.002 + 0.003, abs=0.0006)
        assert phases_in_order([e.phase for e in events], ["close", "look", "close", "verify", "close"])
        assert (correction.corrections, correction.refines) == (1, 2)  # the search asks neither
    finally:
        world.close()


def phases_in_order(phases, wanted):
    """Whether `wanted` appears in `phases` as a subsequence."""
    it = iter(phases)
    return all(any(p == w for p in it) for w in wanted)


def test_verify_config_is_checked():
    for offsets in ((0.0,), (0.02,), (0.001,) * 5, (float("nan"),)):
        with pytest.raises(ConfigError, match="search_offsets_m"):
            VerifyConfig(search_offsets_m=offsets)
    assert VerifyConfig(reopen_in_place=False, search_offsets_m=(), fresh_attempts=0).max_closes == 1
    with pytest.raises(ConfigError, match="fresh_attempts"):
        VerifyConfig(fresh_attempts=4)


class _BlindUntilReacquired:
    """An observer that sees nothing until the controller says it acquires the needle again."""

    def __init__(self, observer, blind):
        self.observer, self.radius_m, self.blind = observer, observer.radius_m, blind

    def observe(self, holder):
        from houston.core.needle_state import NeedleState

        if self.blind["on"]:
            return NeedleState(found=False, reason="blinded")
        return self.observer.observe(holder)


@pytest.mark.slow
@pytest.mark.parametrize(("method", "recovers"), [("houston_verified", True), ("houston", False)])
def test_a_needle_lost_before_the_grasp_is_acquired_again_by_the_verified_method(
    gentle_sim_options, method, recovers
):
    world = SimWorld(options=gentle_sim_options)
    blind = {"on": True}
    events = []

    def on_event(e):
        events.append(e)
        if e.phase == "reacquire":
            blind["on"] = False

    try:
        controller = build_controller(
            sim_rig(world),
            method,
            world.needle.radius_m,
            on_event=on_event,
            wrap_observer=lambda o: _BlindUntilReacquired(o, blind),
        )
        world.reset(5, seed=5)
        result = controller.handover("PSM1")
        reacquired = [e for e in events if e.phase == "reacquire"]
        if recovers:
            assert len(reacquired) == 1 and reacquired[0].text.startswith("acquire")
            assert result.success and tuple(world.holders) == ("PSM2",)
        else:
            assert not reacquired and not result.success and result.phase == "acquire"
    finally:
        world.close()
