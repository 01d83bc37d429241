"""What of a viewer's websocket reaches viser: the frames its browser sends are read as they pass
(RFC 6455: masked client frames; viser turns compression off, so no extension bits), and a
message goes on only if it is one a viewer may send (VIEWER_MESSAGES: its camera, which the page
needs to count it as connected and which moves nothing but its own view). Every other message
(a button, a checkbox, a hotkey, Stop, a click in the scene, a share request, a text frame) is
dropped whole, all its fragments; control frames (ping, pong, close) pass. A frame no browser
sends (unmasked, extension bits, a message over MAX_VIEWER_MESSAGE_BYTES, a continuation with no
start) ends the connection (`ViewerProtocolError`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import msgspec

from houston.core.errors import HoustonError

__all__ = ["MAX_VIEWER_MESSAGE_BYTES", "VIEWER_MESSAGES", "ViewerFrames", "ViewerProtocolError", "allowed"]

# The viser messages a viewer's browser may send: its camera only.
VIEWER_MESSAGES = frozenset({"ViewerCameraMessage"})
# Longest message (bytes) a viewer may send; a camera message is about 300.
MAX_VIEWER_MESSAGE_BYTES = 64 * 1024
_CONTINUATION, _BINARY, _FIRST_CONTROL = 0x0, 0x2, 0x8


class ViewerProtocolError(HoustonError):
    """A viewer's websocket sent a frame no browser sends; the gate closes it."""


def _unmask(payload: bytes, mask: bytes) -> bytes:
    n = len(payload)
    key = (mask * (n // 4 + 1))[:n]
    return (int.from_bytes(payload, "big") ^ int.from_bytes(key, "big")).to_bytes(n, "big")


def allowed(message: bytes) -> bool:
    """Whether an (unmasked) binary message is one a viewer may send."""
    try:
        decoded = msgspec.msgpack.decode(message)
    except msgspec.DecodeError:
        return False
    return isinstance(decoded, dict) and decoded.get("type") in VIEWER_MESSAGES


@dataclass
class ViewerFrames:
    """Client-to-server bytes of one viewer's websocket in (`feed`), what may go on to viser out.
    `dropped`: messages dropped so far, `passed`: messages passed."""

    dropped: int = 0
    passed: int = 0
    _buffer: bytearray = field(default_factory=bytearray)
    _frames: list[bytes] = field(default_factory=list)  # the raw frames of the message in progress
    _payload: bytearray = field(default_factory=bytearray)
    _opcode: int | None = None  # of the message in progress

    def feed(self, data: bytes) -> bytes:
        """The bytes among those received so far that may go on (whole frames only)."""
        self._buffer += data
        out = bytearray()
        while (frame := self._next_frame()) is not None:
            raw, fin, opcode, payload = frame
            if opcode >= _FIRST_CONTROL:
                out += raw
                continue
            if (opcode == _CONTINUATION) == (self._opcode is None):
                raise ViewerProtocolError("a continuation frame with no message, or a message inside one")
            if opcode != _CONTINUATION:
                self._opcode = opcode
            self._frames.append(raw)
            self._payload += payload
            if len(self._payload) > MAX_VIEWER_MESSAGE_BYTES:
                raise ViewerProtocolError(f"a message over {MAX_VIEWER_MESSAGE_BYTES} bytes")
            if fin:
                if self._opcode == _BINARY and allowed(bytes(self._payload)):
                    out += b"".join(self._frames)
                    self.passed += 1
                else:
                    self.dropped += 1
                self._frames, self._payload, self._opcode = [], bytearray(), None
        return bytes(out)

    def _next_frame(self) -> tuple[bytes, bool, int, bytes] | None:
        """(raw frame, FIN, opcode, unmasked payload) of the next whole frame in the buffer."""
        buf = self._buffer
        if len(buf) < 2:
            return None
        if buf[0] & 0x70:
            raise ViewerProtocolError("a frame with extension bits")
        if not buf[1] & 0x80:
            raise ViewerProtocolError("an unmasked client frame")
        length, start = buf[1] & 0x7F, 2
        if length >= 126:
            size = 2 if length == 126 else 8
            if len(buf) < 2 + size:
                return None
            length, start = int.from_bytes(buf[2 : 2 + size], "big"), 2 + size
        if length > MAX_VIEWER_MESSAGE_BYTES:
            raise ViewerProtocolError(f"a frame over {MAX_VIEWER_MESSAGE_BYTES} bytes")
        end = start + 4 + length
        if len(buf) < end:
            return None
        raw = bytes(buf[:end])
        del buf[:end]
        mask = raw[start : start + 4]
        return raw, bool(raw[0] & 0x80), raw[0] & 0x0F, _unmask(raw[start + 4 :], mask)
