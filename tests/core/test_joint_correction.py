"""The joint correction and its file: the features' shape, the inverse that puts the joints where
they were wanted, the file's round trip, and malformed files refused in one line."""

from dataclasses import replace

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.core.joint_correction import (
    ArmCorrection,
    JointCorrections,
    correction_path_beside,
    feature_count,
    monomial_powers,
)


def _correction(rng: np.random.Generator, degree: int = 2) -> ArmCorrection:
    rows = feature_count(degree)
    weights = rng.normal(scale=0.02 / rows, size=(rows, 6))
    centre = rng.normal(size=6)
    return ArmCorrection(
        degree, centre, np.full(6, 0.3), weights, np.eye(4), centre[None, :], 10.0, {"median": 0.4}
    )


def test_the_monomials_of_six_joints_are_counted_as_the_binomial_says():
    for degree, count in ((0, 1), (1, 7), (2, 28), (3, 84)):
        powers = monomial_powers(degree)
        assert powers.shape == (count, 6)
        assert len({tuple(p) for p in powers}) == count
        assert powers.sum(axis=1).max() == degree


def test_the_offset_is_the_weights_on_the_features_and_the_directions_add_the_backlash():
    rng = np.random.default_rng(0)
    c = _correction(rng)
    q = c.centre + rng.normal(scale=0.2, size=6)
    up, down = np.ones(6), -np.ones(6)
    # The direction's weight is the last six rows: moving up and down differ by twice them.
    np.testing.assert_allclose(c.offset(q, up) - c.offset(q, down), 2 * c.weights[-6:].sum(axis=0))
    # At the centre, with no direction known, nothing is left: the constant is the base's.
    np.testing.assert_allclose(c.offset(c.centre, np.zeros(6)), np.zeros(6))
    # Along one joint, the linear row is the slope per unit of the normalised joint.
    step = np.zeros(6)
    step[2] = 1e-6 * c.scale[2]
    slope = (c.offset(c.centre + step, np.zeros(6)) - c.offset(c.centre - step, np.zeros(6))) / 2e-6
    np.testing.assert_allclose(
        slope, c.weights[monomial_powers(c.degree)[1:].tolist().index([0, 0, 1, 0, 0, 0])], rtol=1e-5
    )


def test_the_encoder_command_puts_the_joints_where_they_were_wanted():
    rng = np.random.default_rng(1)
    c = _correction(rng, degree=3)
    for _ in range(20):
        wanted = c.centre + rng.normal(scale=0.3, size=6)
        direction = rng.choice([-1.0, 0.0, 1.0], 6)
        q = c.encoder_for(wanted, direction)
        np.testing.assert_allclose(c.true_joints(q, direction), wanted, atol=1e-9)


def test_the_file_round_trips_every_number(tmp_path):
    rng = np.random.default_rng(2)
    both = JointCorrections({"PSM1": _correction(rng), "PSM2": _correction(rng, degree=1)})
    path = tmp_path / "bench.correction.json"
    path.write_text(both.to_text())
    back = JointCorrections.load(path)
    for name, arm in both.arms.items():
        again = back.arms[name]
        assert again.degree == arm.degree
        assert again.radius == arm.radius
        for field in ("centre", "scale", "weights", "T_world_base", "support"):
            np.testing.assert_array_equal(getattr(again, field), getattr(arm, field))
        assert dict(again.held_out_mm) == dict(arm.held_out_mm)


def test_the_correction_lies_beside_its_bench_file(tmp_path):
    assert correction_path_beside(tmp_path / "lab.toml") == tmp_path / "lab.correction.json"


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("not json", "not JSON"),
        ('{"format": 2, "kind": "houston-joint-correction", "arms": {}}', "format 1"),
        ('{"format": 1, "kind": "houston-joint-correction", "arms": {}}', "no arms"),
        ('{"format": 1, "kind": "houston-joint-correction", "arms": {"PSM1": {"degree": 1}}}', "malformed"),
    ],
)
def test_a_malformed_file_is_refused_in_one_line(tmp_path, text, says):
    path = tmp_path / "c.json"
    path.write_text(text)
    with pytest.raises(ConfigError, match=says) as err:
        JointCorrections.load(path)
    assert "\n" not in str(err.value)


def test_weights_of_the_wrong_shape_are_refused():
    with pytest.raises(ConfigError, match="weights"):
        ArmCorrection(2, np.zeros(6), np.ones(6), np.zeros((7, 6)), np.eye(4), np.zeros((1, 6)), 1.0)


def test_a_missing_file_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"missing\.json does not exist"):
        JointCorrections.load(tmp_path / "missing.json")


def test_the_correction_fades_out_away_from_the_poses_it_was_fitted_on():
    rng = np.random.default_rng(3)
    c = replace(_correction(rng), support=np.array([[0.0] * 6, [0.3, 0, 0, 0, 0, 0]]), radius=1.0)
    along = np.zeros(6)
    for distance, trust in ((0.0, 1.0), (0.5, 1.0), (1.0, 1.0), (1.5, 0.5), (2.0, 0.0), (5.0, 0.0)):
        along[1] = distance * c.scale[1]
        assert c.trust(along) == pytest.approx(trust)
    along[1] = 3 * c.scale[1]
    np.testing.assert_array_equal(c.offset(along, np.ones(6)), np.zeros(6))
