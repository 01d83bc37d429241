"""CDR payloads are byte-for-byte what a ROS 2 publisher produces (checked against an
independent writer of the OMG CDR rules, not only against our own decoder)."""

import struct

import numpy as np
import pytest

from houston.core.interfaces import CameraInfo
from houston.server.bus import ros_convert as rc
from houston.server.bus.cdr import BusDecodeError, decode, encode, msg_class, typestore


class CdrWriter:
    """Little-endian CDR with the 4-byte encapsulation header; alignment counts from the body."""

    def __init__(self):
        self.body = bytearray()

    def align(self, n):
        self.body += b"\0" * (-len(self.body) % n)

    def put(self, fmt, *values):
        self.align(struct.calcsize(fmt[-1]))
        self.body += struct.pack("<" + fmt, *values)

    def string(self, s):
        data = s.encode() + b"\0"
        self.put("I", len(data))
        self.body += data

    def header(self, sec, nanosec, frame_id):
        self.put("i", sec)
        self.put("I", nanosec)
        self.string(frame_id)

    def doubles(self, values, sequence=True):
        if sequence:
            self.put("I", len(values))
        if len(values):
            self.align(8)
            self.body += struct.pack(f"<{len(values)}d", *values)

    def bytes(self):
        return b"\x00\x01\x00\x00" + bytes(self.body)


def test_pose_stamped_layout():
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.2, 0.3]
    payload = encode(rc.pose_stamped_msg(T, 12.25, "world"))
    w = CdrWriter()
    w.header(12, 250_000_000, "world")
    w.put("3d", 0.1, -0.2, 0.3)
    w.put("4d", 0.0, 0.0, 0.0, 1.0)
    assert payload == w.bytes()
    assert len(payload) == 84


def test_joint_state_layout():
    payload = encode(rc.joint_state_msg(("a", "bc"), np.array([1.0, -2.5]), 3.0, "base"))
    w = CdrWriter()
    w.header(3, 0, "base")
    w.put("I", 2)
    w.string("a")
    w.string("bc")
    w.doubles([1.0, -2.5])
    w.doubles([])
    w.doubles([])
    assert payload == w.bytes()


def test_image_layout():
    rgb = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    payload = encode(rc.image_msg(rgb, 1.5, "cam"))
    w = CdrWriter()
    w.header(1, 500_000_000, "cam")
    w.put("I", 2)
    w.put("I", 3)
    w.string("rgb8")
    w.put("B", 0)
    w.put("I", 9)
    w.put("I", rgb.size)
    w.body += rgb.tobytes()
    assert payload == w.bytes()


def test_camera_info_layout():
    K = np.array([[700.0, 0, 639.5], [0, 700.0, 359.5], [0, 0, 1]])
    P = np.hstack([K, [[-44.1], [0], [0]]])
    info = CameraInfo(1280, 720, K, P, "stereo_right_optical")
    payload = encode(rc.camera_info_msg(info, 0.0))
    w = CdrWriter()
    w.header(0, 0, "stereo_right_optical")
    w.put("I", 720)
    w.put("I", 1280)
    w.string("plumb_bob")
    w.doubles([0.0] * 5)
    w.doubles(list(K.ravel()), sequence=False)
    w.doubles(list(np.eye(3).ravel()), sequence=False)
    w.doubles(list(P.ravel()), sequence=False)
    w.put("I", 0)
    w.put("I", 0)
    w.put("4I", 0, 0, 0, 0)
    w.put("B", 0)
    assert payload == w.bytes()


def test_round_trips_through_the_typestore():
    for typename in (
        "crtk_msgs/msg/OperatingState",
        "houston_msgs/msg/NeedleState",
        "houston_msgs/msg/TrialEvent",
    ):
        assert typename in typestore().types
    msg = rc.operating_state_msg("ENABLED", True, 4.5)
    assert decode(encode(msg), "crtk_msgs/msg/OperatingState").is_busy is True
    needle = msg_class("houston_msgs/msg/NeedleState")
    assert needle.__msgtype__ == "houston_msgs/msg/NeedleState"


@pytest.mark.parametrize(
    "payload",
    [
        b"",
        b"\x00",
        b"garbage!",
        b"\x00\x01\x00\x00\xff",
        bytes(range(256)),
        b"\x00\x01\x00\x00" + b"\xff" * 40,
    ],
)
def test_garbage_is_a_decode_error(payload):
    with pytest.raises(BusDecodeError):
        decode(payload, "geometry_msgs/msg/PoseStamped")


def test_wrong_message_type_is_a_decode_error():
    joint = encode(rc.joint_state_msg(("a",), np.array([1.0]), 0.0))
    with pytest.raises(BusDecodeError):
        decode(joint, "geometry_msgs/msg/PoseStamped")


def test_an_interrupt_while_decoding_stays_an_interrupt(monkeypatch):
    from houston.core.errors import Interrupted
    from houston.server.bus import cdr

    payload = cdr.encode(msg_class("houston_msgs/msg/SimStep")(duration_s=1.0, until_idle=""))

    def interrupted(*_):
        raise Interrupted("stopped by SIGINT")

    monkeypatch.setattr(cdr.typestore(), "deserialize_cdr", interrupted)
    with pytest.raises(Interrupted):
        cdr.decode(payload, "houston_msgs/msg/SimStep")
