"""Mask labelling on snapshots: proposals from the network and its circle, edits, decisions
stored crash-safely and resumed, undo, and the scripted operator's labels matching what it sees."""

import shutil

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.perception.arc_label import Stroke, mask_iou
from houston.perception.dataset import load_dataset
from houston.server.datasets.mask_labels import (
    ACCEPTED,
    JOURNAL,
    REJECTED,
    MaskLabels,
    MaskLabelSession,
    ScriptedOperator,
)
from houston.server.datasets.pair_estimates import make_estimator
from houston.server.datasets.snapshot import render_stereo_snapshots
from houston.sim.world import SimWorld

WIRE_M = 0.0008


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    root = tmp_path_factory.mktemp("pairs")
    world = SimWorld()  # full size: at half, too few row peaks for a circle
    render_stereo_snapshots(world, root, 3, seed=4)
    world.close()
    return root


@pytest.fixture(scope="module")
def estimator():
    return make_estimator()


def _session(pairs, out, estimator) -> MaskLabelSession:
    return MaskLabelSession(pairs, out, estimator, WIRE_M)


def test_the_scripted_operator_labels_what_it_sees_and_the_dataset_reads_back(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    assert session.status().startswith("0 accepted, 0 rejected of 3")
    operator = ScriptedOperator()
    seen = []
    while not session.done:
        seen.append(session.truth_masks())
        assert operator.label(session) == ACCEPTED
    samples = load_dataset(tmp_path / "in_gripper")
    assert len(samples) == 3
    for sample, (left, right) in zip(samples, seen, strict=True):
        assert sample.left.shape[:2] == sample.left_mask.shape == left.shape
        # Accepted as proposed, or corrected to what it sees: at least as good as it accepts.
        assert (
            min(mask_iou(sample.left_mask, left), mask_iou(sample.right_mask, right)) >= operator.accept_iou
        )
        assert sample.left_info.width == left.shape[1]
    assert any(d["proposed_arc"] for d in MaskLabels(tmp_path).decisions())  # the network's circle
    tally = MaskLabels(tmp_path).tally()
    assert tally.accepted == 3 and tally.actions >= 3 and "per image" in tally.line()


def test_edits_undo_one_by_one_then_the_last_decision(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    first = session.masks()
    session.stroke(Stroke("left", ((5.0, 5.0),), 2.0, True))
    assert session.masks()[0][5, 5] and session.undo() == "the last edit"
    np.testing.assert_array_equal(session.masks()[0], first[0])
    session.accept()
    session.reject()
    assert session.counts() == (1, 1, 3)
    assert "rejected" in session.undo()  # the reject taken back, its pair reopened
    assert session.counts() == (1, 0, 3) and session.name(session.folders[session.index]) == "pair_0001"
    assert "accepted" in session.undo()
    assert session.counts() == (0, 0, 3) and not (tmp_path / "in_gripper" / "manifest.jsonl").read_text()
    assert session.undo().startswith("nothing")


def test_a_killed_labeller_resumes_after_its_last_whole_line(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    session.accept()
    session.reject()
    journal = tmp_path / JOURNAL
    journal.write_bytes(journal.read_bytes()[:-7])  # the reject's line torn by a kill
    again = _session(pairs, tmp_path, estimator)
    assert again.counts() == (1, 0, 3) and again.name(again.folders[again.index]) == "pair_0001"
    again.reject()
    assert [d["verdict"] for d in MaskLabels(tmp_path).decisions()] == [ACCEPTED, REJECTED]


def test_without_a_circle_there_is_nothing_to_turn_and_bad_folders_are_one_line(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    session.draft.arc = None
    with pytest.raises(HoustonError, match="no circle"):
        session.move(np.zeros(3))
    (tmp_path / "nothing").mkdir()
    with pytest.raises(HoustonError, match=r"--pairs .* holds no stereo snapshot"):
        _session(tmp_path / "nothing", tmp_path / "out", estimator)
    copy = tmp_path / "copy"
    shutil.copytree(pairs / "pair_0000", copy / "pair_0000")
    (copy / "pair_0000" / "truth_left_mask.png").unlink()
    blind = _session(copy, tmp_path / "blind", estimator)
    with pytest.raises(HoustonError, match="truth masks"):
        ScriptedOperator().label(blind)
