"""Trial recordings: one rosbag2 MCAP file per trial that an independent MCAP reader (and so
Foxglove) opens; older bag directories still load."""

import json
import shutil

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from houston.control.handover_events import HandoverEvent
from houston.core.errors import ConfigError
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import decode
from houston.server.eval.trial import run_trial
from houston.server.recordings import writer as recording_module
from houston.server.recordings.writer import (
    CLOUD,
    EVENTS,
    NEEDLE_STATE,
    TRUE_NEEDLE,
    VERDICT,
    TrialRecorder,
    image_topic,
    pose_topic,
)
from houston.sim.world import SimWorld


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    world = SimWorld()
    recorder = TrialRecorder()
    outcome = run_trial(world, 3, "PSM1", "open_loop", seed=3, recorder=recorder)
    path = recorder.write(tmp_path_factory.mktemp("rec") / "trial.mcap", verdict=outcome.to_json())
    world.close()
    return path, outcome


def _messages(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        yield from reader.iter_messages()


@pytest.mark.slow
def test_the_recording_is_one_file_with_its_schemas(bag):
    path, _ = bag
    assert path.is_file() and not path.is_dir()
    assert [p.name for p in path.parent.iterdir()] == [path.name]  # no staging left beside it
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert summary is not None and summary.channels and summary.chunk_indexes
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg" and schema.data
        assert summary.statistics.channel_message_counts[channel.id] > 0


def test_an_mcap_reader_sees_standard_ros2_topics(bag):
    path, _ = bag
    types, counts = {}, {}
    for schema, channel, _ in _messages(path):
        assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
        types[channel.topic] = schema.name
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert types[image_topic("stereo_left")] == "sensor_msgs/msg/CompressedImage"
    assert types[CLOUD] == "sensor_msgs/msg/PointCloud2"
    assert types[pose_topic("PSM1")] == types[TRUE_NEEDLE] == "geometry_msgs/msg/PoseStamped"
    assert types["/PSM2/jaw/measured_js"] == "sensor_msgs/msg/JointState"
    assert types["/stereo/left/camera_info"] == "sensor_msgs/msg/CameraInfo"
    assert counts[VERDICT] == 1 and counts[EVENTS] >= 5 and counts[NEEDLE_STATE] >= 3


def test_messages_decode_back_to_what_was_seen(bag):
    path, outcome = bag
    phases, times = [], []
    for _, channel, message in _messages(path):
        times.append(message.log_time)
        if channel.topic == VERDICT:
            assert json.loads(decode(message.data, "std_msgs/msg/String").data)["success"] == outcome.success
        elif channel.topic == EVENTS:
            phases.append(json.loads(decode(message.data, "std_msgs/msg/String").data)["phase"])
        elif channel.topic == image_topic("stereo_left"):
            rgb = rc.rgb_from_compressed(decode(message.data, "sensor_msgs/msg/CompressedImage"))
            assert rgb.ndim == 3 and rgb.shape[2] == 3
        elif channel.topic == CLOUD:
            points, inlier = rc.cloud_from_msg(decode(message.data, "sensor_msgs/msg/PointCloud2"))
            assert points.dtype == np.float32 and len(points) == len(inlier)
    assert times == sorted(times)
    assert "acquire" in phases and "close" in phases


def test_ros2_bag_tooling_reads_the_file(bag):
    path, _ = bag
    with AnyReader([path]) as reader:
        topics = {c.topic for c in reader.connections}
        assert {VERDICT, CLOUD, image_topic("stereo_right")} <= topics
        assert reader.message_count > 100


def test_review_reads_the_scene_at_any_moment(bag):
    from houston.server.recordings.reader import Recording

    path, outcome = bag
    recording = Recording(path)
    assert recording.verdict()["success"] == outcome.success
    t0, t1 = recording.span_s
    events = recording.events()
    assert [t for t, _ in events] == sorted(t for t, _ in events) and events[0][1]["phase"] == "acquire"
    early, late = recording.at(t0), recording.at(t1)
    assert late.images["stereo_left"].ndim == 3 and set(late.poses) == set(late.joints) == {"PSM1", "PSM2"}
    assert late.joints["PSM1"].shape == (6,)
    assert late.needle is not None and late.cloud is not None and late.event is not None
    assert len(early.images) <= len(late.images)


def test_an_older_bag_directory_still_loads(bag, tmp_path):
    from houston.server.recordings.reader import Recording, read_verdict

    path, outcome = bag
    old = tmp_path / "trial.mcap"  # the older layout: a bag directory named like the file
    old.mkdir()
    shutil.copy(path, old / "trial.mcap.mcap")
    (old / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    recording = Recording(old)
    assert recording.path == old / "trial.mcap.mcap"
    assert recording.verdict()["success"] == outcome.success == read_verdict(old)["success"]
    assert recording.span_s == Recording(path).span_s


def _small_recorder() -> TrialRecorder:
    recorder = TrialRecorder()
    recorder.event(HandoverEvent("acquire", "PSM1", text="start"))
    return recorder


def test_writing_over_an_older_directory_leaves_one_file(tmp_path):
    from houston.server.recordings.reader import read_verdict

    path = tmp_path / "trial.mcap"
    path.mkdir()
    (path / "trial.mcap.mcap").write_bytes(b"old")
    assert _small_recorder().write(path, verdict={"success": True}) == path
    assert path.is_file() and read_verdict(path) == {"success": True}
    assert [p.name for p in tmp_path.iterdir()] == ["trial.mcap"]


def test_an_interrupted_write_leaves_nothing_under_the_name(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording_module.Writer, "write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        _small_recorder().write(tmp_path / "trial.mcap", verdict={"success": True})
    assert list(tmp_path.iterdir()) == []


def test_a_file_that_is_no_recording_is_a_config_error(bag, tmp_path):
    from houston.server.recordings.reader import Recording, read_verdict

    data = bag[0].read_bytes()
    for n, content in enumerate((b"not an mcap file", data[:3], data[:20], data[: len(data) // 2])):
        junk = tmp_path / f"junk{n}.mcap"
        junk.write_bytes(content)
        for read in (Recording, read_verdict):
            with pytest.raises(ConfigError, match=f"junk{n}.mcap"):
                read(junk)
    with pytest.raises(ConfigError, match="no MCAP recording"):
        Recording(tmp_path / "missing.mcap")
