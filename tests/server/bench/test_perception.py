"""`houston bench perception`: scene bookkeeping per renderer, empty scenes, edge-on needles."""

import numpy as np
import pytest

from houston.core.transforms import make_T, rot_x
from houston.perception.estimator import StereoNeedleEstimator
from houston.server.bench.perception import bench_perception, seen_edge_on
from houston.sim.world import SimWorld


def test_edge_on_is_the_line_of_sight_in_the_needle_plane():
    facing = make_T(p=np.array([0.0, 0.0, 0.3]))  # normal along the optical axis
    assert not seen_edge_on(facing)
    side_on = make_T(rot_x(np.pi / 2), np.array([0.0, 0.0, 0.3]))
    assert seen_edge_on(side_on)
    assert seen_edge_on(make_T(rot_x(np.deg2rad(80)), np.array([0.0, 0.0, 0.3])))
    assert not seen_edge_on(make_T(rot_x(np.deg2rad(60)), np.array([0.0, 0.0, 0.3])))


@pytest.mark.slow
def test_a_blind_estimator_detects_nothing_and_reports_no_false_positive():
    world = SimWorld()  # full-size cameras: the depth baseline's strips need the width
    blind = StereoNeedleEstimator(lambda rgb: np.zeros(rgb.shape[:2], bool))
    result = bench_perception(
        world,
        {"blind": blind},
        scenes=2,
        window=(96, 64),
        progress=False,
        renderers=("pybullet", "raycast"),
        empty_scenes=1,
    )
    assert set(result.methods) == {"blind", "depth-based"}
    for renderer in ("pybullet", "raycast"):
        summary = result.methods["blind"][renderer]
        assert summary["detection_rate"] == 0 and summary["false_positives"] == 0
        assert result.methods["depth-based"][renderer]["false_positives"] == 1  # it always fits the drape
    assert result.scenes == 2 and result.empty_scenes == 1 and 0 <= result.edge_on <= 2
    text = "\n".join(result.lines())
    assert "raycast" in text and "0/1" in text and "render time" in text
    assert set(result.reliability) == {"blind"}  # the stereo RGB methods, not the depth baseline
    assert all(row.answers == 0 for rows in result.reliability["blind"].values() for row in rows)
    assert "blind / raycast: >=0.0: 0" in text
    world.close()
