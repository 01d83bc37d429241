"""The HTTP/1.1 a sign-in gate speaks: a request's head read off a stream and parsed
(`RequestHead`; anything else is `BadRequest`), and the short responses it answers itself
(`response`). Only what the gate decides on is parsed: the request line, the headers, the
query's `token` and the cookies; the head goes on to viser as it came."""

from __future__ import annotations

import asyncio
import re
from dataclasses import dataclass
from http import HTTPStatus
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlencode, urlsplit, urlunsplit

from houston.core.errors import HoustonError

__all__ = [
    "MAX_BODY_BYTES",
    "MAX_HEADERS",
    "MAX_HEAD_BYTES",
    "BadRequest",
    "RequestHead",
    "read_body",
    "read_head",
    "response",
]

# Longest request head (bytes: request line and headers) and most headers the gate reads; a
# browser's are under 2 KiB and 30.
MAX_HEAD_BYTES = 16 * 1024
MAX_HEADERS = 100
# Longest request body (bytes) the gate itself reads: the sign-in form's.
MAX_BODY_BYTES = 4096
_REQUEST_LINE = re.compile(rb"(?P<method>[A-Z]{1,16}) (?P<target>[\x21-\x7e]{1,8000}) HTTP/1\.[01]\r\n")
_HEADER = re.compile(r"(?P<name>[!#$%&'*+.^_`|~0-9A-Za-z-]+):[ \t]*(?P<value>[^\r\n]*?)[ \t]*")


class BadRequest(HoustonError):
    """Bytes that are not an HTTP/1.1 request head the gate accepts."""


@dataclass(frozen=True)
class RequestHead:
    """One request's head: `method`, `target` (path and query, as sent), `headers` (name in lower
    case, value; in order) and `raw`, the bytes as they came (forwarded unchanged)."""

    method: str
    target: str
    headers: tuple[tuple[str, str], ...]
    raw: bytes

    def header(self, name: str) -> str | None:
        """The value of header `name` (any case); several are joined with ", ". None: absent."""
        values = [v for n, v in self.headers if n == name.lower()]
        return ", ".join(values) if values else None

    @property
    def path(self) -> str:
        return urlsplit(self.target).path

    @property
    def is_upgrade(self) -> bool:
        """Whether it asks to become a websocket."""
        return (self.header("upgrade") or "").strip().lower() == "websocket"

    def query(self, name: str) -> str | None:
        """The first value of query parameter `name`, None if absent."""
        values = parse_qs(urlsplit(self.target).query, keep_blank_values=True).get(name)
        return values[0] if values else None

    def without_query(self, name: str) -> str:
        """The target with query parameter `name` taken out (where a sign-in URL redirects to)."""
        parts = urlsplit(self.target)
        kept = [
            (k, v) for k, vs in parse_qs(parts.query, keep_blank_values=True).items() if k != name for v in vs
        ]
        return urlunsplit(("", "", parts.path or "/", urlencode(kept), ""))

    def cookie(self, name: str) -> str | None:
        """The value of cookie `name`, None if absent or the Cookie header does not parse."""
        header = "; ".join(v for n, v in self.headers if n == "cookie")
        if not header:
            return None
        jar: SimpleCookie = SimpleCookie()
        try:
            jar.load(header)
        except CookieError:
            return None
        morsel = jar.get(name)
        return None if morsel is None else morsel.value


def parse_head(raw: bytes) -> RequestHead:
    """`raw` (a request line, headers, the empty line) parsed; BadRequest if it is not one."""
    line_end = raw.find(b"\r\n") + 2
    match = _REQUEST_LINE.fullmatch(raw[:line_end])
    if match is None:
        raise BadRequest("not an HTTP/1.x request line")
    lines = raw[line_end:].decode("latin-1").split("\r\n")
    if lines[-2:] != ["", ""]:
        raise BadRequest("the head does not end with an empty line")
    headers = []
    for line in lines[:-2]:
        header = _HEADER.fullmatch(line)
        if header is None:
            raise BadRequest("a malformed header line")
        headers.append((header["name"].lower(), header["value"]))
    if len(headers) > MAX_HEADERS:
        raise BadRequest(f"more than {MAX_HEADERS} headers")
    return RequestHead(match["method"].decode(), match["target"].decode(), tuple(headers), raw)


async def read_head(reader: asyncio.StreamReader) -> RequestHead:
    """The next request head on `reader` (at most MAX_HEAD_BYTES); BadRequest for anything else,
    told as soon as its first line shows it (a websocket frame or random bytes: at once)."""
    try:
        method = bytearray()
        while not method.endswith(b" "):  # a method of capitals, then a space: else refused at once
            method += await reader.readexactly(1)
            if len(method) > 17 or not (method[-1:] == b" " or b"A" <= method[-1:] <= b"Z"):
                raise BadRequest("not an HTTP/1.x request line")
        head = bytes(method) + await reader.readuntil(b"\r\n")
        if _REQUEST_LINE.fullmatch(head) is None:
            raise BadRequest("not an HTTP/1.x request line")
        while not head.endswith(b"\r\n\r\n"):
            head += await reader.readuntil(b"\r\n")
            if len(head) > MAX_HEAD_BYTES:
                raise BadRequest(f"a request head over {MAX_HEAD_BYTES} bytes")
    except asyncio.LimitOverrunError:
        raise BadRequest(f"a request head over {MAX_HEAD_BYTES} bytes") from None
    except asyncio.IncompleteReadError:
        raise BadRequest("the connection closed inside the request head") from None
    return parse_head(head)


async def read_body(reader: asyncio.StreamReader, head: RequestHead) -> bytes:
    """The body of `head`'s request, by its Content-Length (at most MAX_BODY_BYTES)."""
    length = head.header("content-length")
    if length is None or not length.isdigit() or int(length) > MAX_BODY_BYTES:
        raise BadRequest(f"a body needs a Content-Length of at most {MAX_BODY_BYTES} bytes")
    try:
        return await reader.readexactly(int(length))
    except asyncio.IncompleteReadError:
        raise BadRequest("the connection closed inside the request body") from None


def response(status: HTTPStatus, body: bytes = b"", headers: tuple[tuple[str, str], ...] = ()) -> bytes:
    """A whole HTTP/1.1 response the gate answers itself, closing the connection after it."""
    content_type = "text/html; charset=utf-8" if body.startswith(b"<!doctype html>") else "text/plain"
    lines = [
        f"HTTP/1.1 {status.value} {status.phrase}",
        f"Content-Type: {content_type}",
        f"Content-Length: {len(body)}",
        "Cache-Control: no-store",
        "Connection: close",
        *(f"{name}: {value}" for name, value in headers),
    ]
    return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body
