"""A viewer's websocket frames: its camera passes, every press is dropped whole (fragments too),
control frames pass, frames no browser sends end the connection."""

import os

import msgspec
import pytest

from houston.server.console.viewer_frames import MAX_VIEWER_MESSAGE_BYTES, ViewerFrames, ViewerProtocolError


def frame(payload: bytes, opcode: int = 0x2, fin: bool = True, masked: bool = True) -> bytes:
    """One client frame as a browser sends it (masked)."""
    head = bytes([(0x80 if fin else 0) | opcode])
    n = len(payload)
    bit = 0x80 if masked else 0
    if n < 126:
        head += bytes([bit | n])
    elif n < 65536:
        head += bytes([bit | 126]) + n.to_bytes(2, "big")
    else:
        head += bytes([bit | 127]) + n.to_bytes(8, "big")
    if not masked:
        return head + payload
    mask = os.urandom(4)
    return head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload))


CAMERA = msgspec.msgpack.encode({"type": "ViewerCameraMessage", "wxyz": [1, 0, 0, 0]})
PRESS = msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": "x", "updates": {"value": True}})
HOTKEY = msgspec.msgpack.encode({"type": "CommandTriggerMessage", "uuid": "stop"})


def test_the_camera_passes_and_presses_and_hotkeys_are_dropped():
    frames = ViewerFrames()
    camera = frame(CAMERA)
    assert frames.feed(camera + frame(PRESS) + frame(HOTKEY)) == camera
    assert (frames.passed, frames.dropped) == (1, 2)


def test_frames_split_anywhere_come_out_whole():
    frames = ViewerFrames()
    data = frame(CAMERA) + frame(PRESS) + frame(CAMERA)
    out = b"".join(frames.feed(data[i : i + 3]) for i in range(0, len(data), 3))
    assert frames.passed == 2 and frames.dropped == 1 and len(out) == len(data) - len(frame(PRESS))


def test_a_fragmented_press_is_dropped_with_a_ping_between_its_fragments_passing():
    frames = ViewerFrames()
    ping = frame(b"", opcode=0x9)
    out = frames.feed(frame(PRESS[:5], fin=False) + ping + frame(PRESS[5:], opcode=0x0))
    assert out == ping and frames.dropped == 1


def test_text_frames_and_garbage_are_dropped():
    frames = ViewerFrames()
    text = msgspec.json.encode({"type": "ViewerCameraMessage"})
    assert frames.feed(frame(text, opcode=0x1) + frame(b"\xc1\xff")) == b""
    assert frames.dropped == 2


@pytest.mark.parametrize(
    "data",
    [
        frame(CAMERA, masked=False),
        bytes([0xC2]) + frame(CAMERA)[1:],  # RSV1: compression nobody agreed to
        frame(b"x", opcode=0x0),  # a continuation of nothing
        frame(b"x" * (MAX_VIEWER_MESSAGE_BYTES + 1)),
    ],
)
def test_frames_no_browser_sends_end_the_connection(data):
    with pytest.raises(ViewerProtocolError):
        ViewerFrames().feed(data)
