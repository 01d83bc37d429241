"""The scripted person labels as a person does, clicking on the wire it sees: its labels overlap
what it sees as its rule asks, and every click, stroke and accept is counted as an action."""

import numpy as np
import pytest

from houston.core.errors import HoustonError
from houston.perception.arc_label import mask_iou
from houston.perception.dataset import load_dataset
from houston.server.datasets.mask_labels import ACCEPTED, MaskLabels, MaskLabelSession
from houston.server.datasets.pair_estimates import make_estimator
from houston.server.datasets.scripted_labeller import CLICK_STEP_PX, ScriptedOperator
from houston.server.datasets.snapshot import render_stereo_snapshots
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def pairs(tmp_path_factory):
    root = tmp_path_factory.mktemp("pairs")
    world = SimWorld()  # full size: at half, too few row peaks for a circle
    render_stereo_snapshots(world, root, 2, seed=4)
    world.close()
    return root


def test_it_clicks_on_the_wire_it_sees_and_its_actions_are_counted(pairs, tmp_path):
    session = MaskLabelSession(pairs, tmp_path, make_estimator(), 0.0008)
    operator = ScriptedOperator()
    seen = []
    while not session.done:
        seen.append(session.truth_masks())
        assert operator.label(session) == ACCEPTED
    decisions = MaskLabels(tmp_path).decisions()
    for decision, (left, right) in zip(decisions, seen, strict=True):
        # each click, stroke and the accept: one action each
        assert decision["actions"] == len(decision["clicks"]) + len(decision["strokes"]) + 1
        for click in decision["clicks"]:
            mask = left if click["image"] == "left" else right
            wire = np.argwhere(mask)[:, ::-1]
            assert np.min(np.linalg.norm(wire - [click["u"], click["v"]], axis=1)) <= 1.5  # on the wire
            assert click["u"] / CLICK_STEP_PX == pytest.approx(round(click["u"] / CLICK_STEP_PX))
    for sample, (left, right) in zip(load_dataset(tmp_path / "in_gripper"), seen, strict=True):
        assert min(mask_iou(sample.left_mask, left), mask_iou(sample.right_mask, right)) >= 0.6
    tally = MaskLabels(tmp_path).tally()
    assert tally.accepted == 2 and tally.actions == sum(d["actions"] for d in decisions)
    assert any(d["proposed_arc"] for d in decisions)  # the network's circle was the start


def test_it_needs_the_truth_masks_and_sensible_settings(pairs, tmp_path):
    import shutil

    shutil.copytree(pairs / "pair_0000", tmp_path / "copy" / "pair_0000")
    (tmp_path / "copy" / "pair_0000" / "truth_left_mask.png").unlink()
    blind = MaskLabelSession(tmp_path / "copy", tmp_path / "blind", make_estimator(), 0.0008)
    with pytest.raises(HoustonError, match="truth masks"):
        ScriptedOperator().label(blind)
    with pytest.raises(HoustonError, match="accept_iou"):
        ScriptedOperator(accept_iou=0.0)
