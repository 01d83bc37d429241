"""A raw client of a sign-in gate, for `houston bench signin` and the tests: one request (or any
bytes) on a fresh TCP connection from a chosen source address, the whole answer read back; the
request heads of a page, a websocket upgrade and the sign-in form; a websocket frame as a
browser sends it (masked); and whether an answer served anything of viser's."""

from __future__ import annotations

import os
import socket
import ssl

import msgspec
import viser

__all__ = [
    "ANSWER_TIMEOUT_S",
    "client_frame",
    "exchange",
    "form_head",
    "page_head",
    "press_message",
    "served",
    "status_of",
    "upgrade_head",
]

# Longest wait (s) for a whole answer on one connection.
ANSWER_TIMEOUT_S = 10.0


def exchange(
    host: str,
    port: int,
    data: bytes,
    source: str | None = None,
    tls: ssl.SSLContext | None = None,
    more: bytes = b"",
) -> bytes:
    """Send `data` (then `more`, as a second write) on a new connection to `host`:`port` from
    address `source` (None: the kernel's choice) and read until the other side closes; what came
    back (b"" where it reset or timed out before any answer)."""
    answer = bytearray()
    try:
        with socket.create_connection(
            (host, port), timeout=ANSWER_TIMEOUT_S, source_address=(source, 0) if source else None
        ) as raw:
            sock = tls.wrap_socket(raw, server_hostname=host) if tls is not None else raw
            sock.sendall(data)
            if more:
                sock.sendall(more)
            while chunk := sock.recv(65536):
                answer += chunk
    except (ConnectionError, TimeoutError, ssl.SSLError):
        pass
    return bytes(answer)


def status_of(answer: bytes) -> int | None:
    """The HTTP status of an answer, None if it is not an HTTP response."""
    parts = answer.split(b" ", 2)
    if len(parts) < 2 or not parts[0].startswith(b"HTTP/1.") or not parts[1].isdigit():
        return None
    return int(parts[1])


def served(answer: bytes) -> bool:
    """Whether an answer served something: a page or a websocket (200, 101), or a byte of viser's."""
    return status_of(answer) in (101, 200) or b"viser" in answer.lower()


def page_head(host: str, port: int, target: str = "/", headers: tuple[str, ...] = ()) -> bytes:
    """A browser's GET of `target`, with extra header lines `headers` ("Cookie: a=b")."""
    lines = [f"GET {target} HTTP/1.1", f"Host: {host}:{port}", "Accept: text/html", *headers]
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def upgrade_head(host: str, port: int, target: str = "/", headers: tuple[str, ...] = ()) -> bytes:
    """A websocket upgrade of `target` as viser's client asks it (its subprotocol)."""
    return page_head(
        host,
        port,
        target,
        (
            "Upgrade: websocket",
            "Connection: Upgrade",
            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
            "Sec-WebSocket-Version: 13",
            f"Sec-WebSocket-Protocol: viser-v{viser.__version__}",
            *headers,
        ),
    )


def form_head(host: str, port: int, path: str, secret: str) -> bytes:
    """The sign-in form's POST of `secret` to `path`."""
    body = f"secret={secret}".encode()
    lines = [
        f"POST {path} HTTP/1.1",
        f"Host: {host}:{port}",
        "Content-Type: application/x-www-form-urlencoded",
        f"Content-Length: {len(body)}",
    ]
    return ("\r\n".join(lines) + "\r\n\r\n").encode() + body


def press_message(uuid: str, value: object = True) -> bytes:
    """viser's message for pressing (setting) GUI element `uuid`, as its client encodes it."""
    return msgspec.msgpack.encode({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})


def client_frame(payload: bytes, opcode: int = 0x2) -> bytes:
    """One whole masked websocket frame of `payload` (binary by default), as a browser sends it."""
    n = len(payload)
    if n < 126:
        head = bytes([0x80 | opcode, 0x80 | n])
    elif n < 65536:
        head = bytes([0x80 | opcode, 0x80 | 126]) + n.to_bytes(2, "big")
    else:
        head = bytes([0x80 | opcode, 0x80 | 127]) + n.to_bytes(8, "big")
    mask = os.urandom(4)
    key = (mask * (n // 4 + 1))[:n]
    masked = (int.from_bytes(payload, "big") ^ int.from_bytes(key, "big")).to_bytes(n, "big")
    return head + mask + masked
