"""Mask labelling on snapshots: proposals from the network and its circle, clicks the circle is
fitted to, edits, decisions stored crash-safely and resumed, undo, and the scripted operator's
labels matching what it sees."""

import shutil

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.perception.arc_label import Stroke
from houston.server.datasets.mask_labels import (
    ACCEPTED,
    JOURNAL,
    REJECTED,
    MaskLabels,
    MaskLabelSession,
    Proposal,
)
from houston.server.datasets.pair_estimates import make_estimator
from houston.server.datasets.scripted_labeller import ScriptedOperator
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


def test_clicks_fit_the_circle_in_both_images_and_undo_one_by_one(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    seen = session.truth_masks()
    wire = np.argwhere(seen[0])[:, ::-1].astype(float)
    u, v = wire[len(wire) // 2]
    said = session.click("left", float(u), float(v))
    assert "fitted to 1 of 1 clicks" in said and session.draft.actions == 1
    arc = session.arc()
    assert arc is not None and arc.end_rad - arc.start_rad == pytest.approx(session.arc_rad)
    masks = session.masks()
    assert masks[0].any() and masks[1].any()  # one 3D arc drawn in both windows
    assert (
        session.nearest_click("left", u + 1, v, 2.0) == 0
        and session.nearest_click("right", u, v, 2.0) is None
    )
    session.move_click(0, float(u) + 0.5, float(v))
    assert session.draft.clicks[0].u == float(u) + 0.5 and session.draft.actions == 2
    assert session.undo() == "the last edit" and session.draft.clicks[0].u == float(u)
    with pytest.raises(HoustonError, match="outside"):
        session.click("right", -5.0, 10.0)
    session.accept()
    assert MaskLabels(tmp_path).decisions()[0]["clicks"] == [{"image": "left", "u": float(u), "v": float(v)}]


def test_with_no_proposal_three_clicks_place_the_circle(pairs, tmp_path, estimator):
    session = _session(pairs, tmp_path, estimator)
    session.proposal = Proposal(None, session.proposal.masks)
    session.draft.arc = None
    wire = np.argwhere(session.truth_masks()[0])[:, ::-1].astype(float)
    picks = wire[[0, len(wire) // 2, -1]]
    assert "2 more click" in session.click("left", *map(float, picks[0])) and session.arc() is None
    session.click("left", *map(float, picks[1]))
    assert "fitted to" in session.click("left", *map(float, picks[2])) and session.arc() is not None


def test_bad_folders_are_one_line(pairs, tmp_path, estimator):
    (tmp_path / "nothing").mkdir()
    with pytest.raises(HoustonError, match=r"--pairs .* holds no stereo snapshot"):
        _session(tmp_path / "nothing", tmp_path / "out", estimator)
    copy = tmp_path / "copy"
    shutil.copytree(pairs / "pair_0000", copy / "pair_0000")
    (copy / "pair_0000" / "truth_left_mask.png").unlink()
    blind = _session(copy, tmp_path / "blind", estimator)
    with pytest.raises(HoustonError, match="truth masks"):
        ScriptedOperator().label(blind)
