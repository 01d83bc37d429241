"""The fixed-point servo: converges, terminates, and stops on refusal."""

import numpy as np
import pytest

from houston.control.servo import FixedPointServo, ServoConfig
from houston.core.errors import ConfigError


def linear_plant(target, gain, noise=0.0, seed=0):
    rng = np.random.default_rng(seed)
    state = {"x": np.array([1.0, -2.0])}

    def estimate():
        return state["x"] + rng.normal(size=2) * noise

    def apply(update):
        state["x"] = state["x"] + update
        return True

    return state, FixedPointServo(
        estimate=estimate,
        distance=lambda x: gain * (target - x),
        size=lambda u: float(np.linalg.norm(u)),
        apply=apply,
        config=ServoConfig(max_iterations=50, tolerance=1e-3),
    )


def test_converges_to_the_target():
    state, servo = linear_plant(np.array([0.2, 0.3]), gain=0.7)
    result = servo.run()
    assert result.converged
    np.testing.assert_allclose(state["x"], [0.2, 0.3], atol=2e-3)
    sizes = [s.update_size for s in result.steps]
    assert sizes == sorted(sizes, reverse=True)


def test_terminates_after_max_iterations_when_it_cannot_converge():
    _, servo = linear_plant(np.zeros(2), gain=1.0, noise=0.1)
    servo.config = ServoConfig(max_iterations=5, tolerance=1e-6)
    result = servo.run()
    assert not result.converged and result.iterations == 5 and "5 iterations" in result.reason


def test_stops_when_the_arm_refuses_and_counts_unseen_states():
    calls = []
    servo = FixedPointServo(
        estimate=lambda: None if len(calls) < 2 and not calls.append(1) else 1.0,
        distance=lambda x: x,
        size=abs,
        apply=lambda u: False,
        config=ServoConfig(max_iterations=10, tolerance=0.1),
    )
    events = []
    result = servo.run(on_step=events.append)
    assert not result.converged and "refused" in result.reason
    assert [s.seen for s in result.steps] == [False, False, True]
    assert events == list(result.steps)


def test_bad_config():
    with pytest.raises(ConfigError):
        ServoConfig(max_iterations=0)


def _overshooting_plant(scale):
    """x -> 0 with a gain that overshoots into a region (x < -0.1) where the state is not seen."""
    state = {"x": 1.0}

    def apply(update):
        state["x"] += update
        return True

    servo = FixedPointServo(
        estimate=lambda: state["x"] if state["x"] >= -0.1 else None,
        distance=lambda x: -1.5 * x,
        size=abs,
        apply=apply,
        config=ServoConfig(max_iterations=20, tolerance=0.02, backoff=0.5),
        scale=scale,
    )
    return state, servo


def test_backs_off_the_last_update_when_the_state_is_lost_and_still_converges():
    state, servo = _overshooting_plant(lambda u, f: u * f)
    result = servo.run()
    assert result.converged and abs(state["x"]) < 0.02
    lost = [s for s in result.steps if not s.seen]
    assert lost and all(s.applied for s in lost)
    # The first loss came right after the first update (1.0 -> -0.5); half of it is undone.
    assert [s.seen for s in result.steps[:3]] == [True, False, True]


def test_without_a_way_to_scale_updates_a_lost_state_is_only_counted():
    state, servo = _overshooting_plant(None)
    result = servo.run()
    assert not result.converged and state["x"] == -0.5
    assert [s.seen for s in result.steps] == [True] + [False] * 19


def test_backoff_must_be_a_fraction():
    with pytest.raises(ConfigError, match="backoff"):
        ServoConfig(backoff=0.0)


def test_out_of_iterations_with_the_state_lost_it_returns_to_where_it_was_last_seen():
    state = {"x": 1.0}

    def apply(update):
        state["x"] += update
        return True

    servo = FixedPointServo(
        estimate=lambda: state["x"] if state["x"] >= 0.95 else None,
        distance=lambda x: -1.5 * x,
        size=abs,
        apply=apply,
        config=ServoConfig(max_iterations=5, tolerance=0.02, backoff=0.5),
        scale=lambda u, f: u * f,
    )
    result = servo.run()
    assert not result.converged and "last seen" in result.reason
    assert [s.seen for s in result.steps] == [True, False, False, False, False]
    assert state["x"] == pytest.approx(1.0)
