"""The dataset format: append-only, resumable, and a killed writer loses at most one sample."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from houston.perception.dataset import MANIFEST, DatasetError, DatasetWriter, load_dataset, read_manifest


def fake(i):
    rng = np.random.default_rng(i)
    rgb = rng.integers(0, 255, (24, 32, 3), dtype=np.uint8)
    mask = rng.random((24, 32)) > 0.9
    return rgb, rgb[:, ::-1].copy(), mask, mask[:, ::-1].copy(), {"kind": "floating", "value": i}


def test_round_trip(tmp_path):
    writer = DatasetWriter(tmp_path)
    for i in range(3):
        writer.append(i, *fake(i))
    samples = load_dataset(tmp_path)
    assert [s.entry["value"] for s in samples] == [0, 1, 2]
    left, _, _, right_mask, _ = fake(1)
    np.testing.assert_array_equal(samples[1].left, left)
    np.testing.assert_array_equal(samples[1].right_mask, right_mask)
    assert writer.done_ids() == {0, 1, 2}


def test_truncated_manifest_line_is_dropped_and_earlier_samples_kept(tmp_path):
    writer = DatasetWriter(tmp_path)
    for i in range(2):
        writer.append(i, *fake(i))
    with open(tmp_path / MANIFEST, "a") as f:
        f.write('{"id": 2, "kind": "flo')  # a writer died here
    assert [e["id"] for e in read_manifest(tmp_path)] == [0, 1]
    writer = DatasetWriter(tmp_path)  # repairs the manifest
    writer.append(2, *fake(2))
    assert [e["id"] for e in read_manifest(tmp_path)] == [0, 1, 2]
    for line in (tmp_path / MANIFEST).read_text().splitlines():
        json.loads(line)


def test_killed_writer_loses_at_most_the_sample_being_written(tmp_path):
    script = textwrap.dedent(
        f"""
        import numpy as np, sys
        from houston.perception.dataset import DatasetWriter
        w = DatasetWriter({str(tmp_path)!r})
        rgb = np.zeros((480, 640, 3), np.uint8)
        m = np.zeros((480, 640), bool)
        i = 0
        while True:
            w.append(i, rgb, rgb, m, m, {{"kind": "floating"}})
            print(i, flush=True)
            i += 1
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    reported = [int(proc.stdout.readline()) for _ in range(5)]
    proc.kill()
    proc.wait()
    ids = [e["id"] for e in read_manifest(tmp_path)]
    assert ids == list(range(len(ids)))
    assert len(ids) >= reported[-1] + 1
    DatasetWriter(tmp_path).append(len(ids), *fake(0))
    assert len(read_manifest(tmp_path)) == len(ids) + 1


def test_empty_dataset_is_a_clear_error(tmp_path):
    with pytest.raises(DatasetError, match="no samples"):
        load_dataset(tmp_path)
