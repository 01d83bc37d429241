"""The audit of self-collected labels counts, per arm and axis, the labels that do not undo the
true offset, by each reading of the truth."""

import numpy as np

from houston.control.demos import DemoDataset
from houston.core.records import JsonlManifest
from houston.server.datasets.label_audit import TRUTH_FILE, audit_labels, format_audit


def test_the_audit_counts_the_wrong_way_labels_per_arm_and_axis(tmp_path):
    data = DemoDataset(tmp_path)
    crop = np.zeros((4, 4, 3), np.uint8)
    truth = JsonlManifest((tmp_path / TRUTH_FILE).parent.mkdir(parents=True) or tmp_path / TRUTH_FILE)
    # (arm, axis, label, axis truth mm, grip truth mm)
    samples = [
        ("PSM1", "x", -1, 2.0, 2.0),  # right: +2 mm is undone by -1
        ("PSM1", "x", 1, 0.5, -0.3),  # wrong by the axis, right by the grip point
        ("PSM1", "y", 1, -4.0, -4.0),
        ("PSM2", "y", -1, -1.0, -1.2),  # wrong by both
    ]
    for arm, axis, label, at_axis, at_grip in samples:
        sample_id = data.append(arm, axis, crop, label, "auto", supervision="self")
        truth.append(
            {
                "id": sample_id,
                "arm": arm,
                "axis": axis,
                "label": label,
                "axis_mm": at_axis,
                "grip_mm": at_grip,
            }
        )
    data.append("PSM2", "x", crop, 1, "auto")  # no truth recorded: left out
    rows = {(r.arm, r.axis): r for r in audit_labels(tmp_path)}
    assert set(rows) == {("PSM1", "x"), ("PSM1", "y"), ("PSM2", "y")}
    assert (rows["PSM1", "x"].samples, rows["PSM1", "x"].wrong_axis, rows["PSM1", "x"].wrong_grip) == (
        2,
        1,
        0,
    )
    assert rows["PSM1", "x"].wrong_axis_share == 0.5 and rows["PSM1", "y"].wrong_axis == 0
    assert (rows["PSM2", "y"].wrong_axis, rows["PSM2", "y"].wrong_grip) == (1, 1)
    assert any("PSM2 y: 1 samples, axis 1 (100.0%)" in line for line in format_audit(rows.values()))
