"""ONNX Runtime sessions: where a model is, its threads, and that it is the export of its checkpoint."""

import json
import shutil

import numpy as np
import pytest

from houston.core.errors import ConfigError
from houston.perception import onnx_session
from houston.perception.onnx_session import (
    SessionConfig,
    default_threads,
    image_batch,
    manifest_path,
    onnx_path,
    open_session,
    read_manifest,
    set_default_threads,
    sha256_file,
)
from houston.perception.segnet import SEGMENTATION_KIND, shipped_weights


def test_a_model_sits_beside_its_checkpoint_with_its_manifest(tmp_path):
    assert onnx_path(tmp_path / "w.pt") == tmp_path / "w.onnx"
    assert onnx_path(tmp_path / "w.onnx") == tmp_path / "w.onnx"
    assert manifest_path(tmp_path / "w.onnx") == tmp_path / "w.onnx.json"
    with pytest.raises(ConfigError, match=r"a \.pt checkpoint or its \.onnx export"):
        onnx_path(tmp_path / "w.pth")
    assert read_manifest(tmp_path / "w.onnx") == {}


def test_images_become_a_float_batch_in_zero_one():
    images = [np.full((2, 3, 3), 255, np.uint8), np.zeros((2, 3, 3), np.uint8)]
    images[1][0, 1] = (51, 102, 0)
    batch = image_batch(images)
    assert batch.shape == (2, 3, 2, 3) and batch.dtype == np.float32 and batch.flags.c_contiguous
    assert batch[0].min() == 1.0
    np.testing.assert_allclose(batch[1, :, 0, 1], [0.2, 0.4, 0.0])


def test_threads_are_checked_and_the_process_default_applies_to_new_sessions(monkeypatch):
    monkeypatch.setattr(onnx_session, "_default", SessionConfig())
    assert default_threads() == 1
    for bad in (0, 65):
        with pytest.raises(ConfigError, match=r"threads must be within 1\.\.64"):
            SessionConfig(bad)
    set_default_threads(2)
    session, _ = open_session(shipped_weights(), "segmentation weights", (SEGMENTATION_KIND,))
    assert session.get_session_options().intra_op_num_threads == 2
    session, _ = open_session(shipped_weights(), "segmentation weights", (SEGMENTATION_KIND,), threads=1)
    assert session.get_session_options().intra_op_num_threads == 1
    assert session.get_providers() == ["CPUExecutionProvider"]


def test_a_stale_export_and_a_model_of_another_kind_are_refused(tmp_path):
    pt = shipped_weights()
    shutil.copy(pt, tmp_path / "w.pt")
    shutil.copy(pt.with_suffix(".onnx"), tmp_path / "w.onnx")
    _, metadata = open_session(tmp_path / "w.pt", "segmentation weights", (SEGMENTATION_KIND,))
    assert metadata["houston_source_sha256"] == sha256_file(tmp_path / "w.pt")
    with pytest.raises(ConfigError, match="is not a HOUSTON grasp policy model"):
        open_session(tmp_path / "w.pt", "grasp policy", ("grasp_axis",))
    (tmp_path / "w.pt").write_bytes(pt.read_bytes() + b"retrained")
    with pytest.raises(ConfigError, match=r"is not the export of .*w\.pt.*houston export onnx --weights"):
        open_session(tmp_path / "w.pt", "segmentation weights", (SEGMENTATION_KIND,))
    open_session(tmp_path / "w.onnx", "segmentation weights", (SEGMENTATION_KIND,))  # asked for by name


def test_every_shipped_manifest_names_its_checkpoint_and_its_sha256():
    for name in ("segnet.pt", "segnet_nosim.pt"):
        pt = shipped_weights(name)
        manifest = json.loads(manifest_path(onnx_path(pt)).read_text())
        assert manifest["source"] == name and manifest["source_sha256"] == sha256_file(pt)
        assert manifest["opset"] >= 17 and set(manifest["inputs"]) == {"rgb"}
