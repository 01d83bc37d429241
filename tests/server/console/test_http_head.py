"""The request heads the sign-in gate reads: what it decides on parsed, anything else refused."""

import asyncio
from http import HTTPStatus

import pytest

from houston.server.console.http_head import MAX_HEAD_BYTES, BadRequest, parse_head, read_head, response


def _read(data: bytes, eof: bool = True):
    async def go():
        reader = asyncio.StreamReader(limit=MAX_HEAD_BYTES)
        reader.feed_data(data)
        if eof:
            reader.feed_eof()
        return await read_head(reader)

    return asyncio.run(go())


def test_a_browsers_head_gives_its_path_query_cookie_and_upgrade():
    raw = (
        b"GET /x/?a=1&token=T0k&b=2 HTTP/1.1\r\nHost: h:1\r\nCookie: other=1; houston-1=S3ss\r\n"
        b"Upgrade: WebSocket\r\n\r\nafter"
    )
    head = _read(raw)
    assert head.raw == raw.removesuffix(b"after")
    assert head.path == "/x/" and head.query("token") == "T0k" and head.query("nope") is None
    assert head.without_query("token") == "/x/?a=1&b=2"
    assert head.cookie("houston-1") == "S3ss" and head.cookie("houston-2") is None
    assert head.is_upgrade and head.header("HOST") == "h:1"


@pytest.mark.parametrize(
    "raw",
    [
        b"\x82\x85abcdhello",  # a websocket frame: refused on its first byte
        b"get / HTTP/1.1\r\n\r\n",
        b"GET / HTTP/2\r\n\r\n",
        b"GET / HTTP/1.1\r\nno colon here\r\n\r\n",
        b"GET / HTTP/1.1\r\nHost: h\r\n",  # closed inside the head
        b"GET / HTTP/1.1\r\n" + b"X-A: " + b"a" * MAX_HEAD_BYTES + b"\r\n\r\n",
    ],
)
def test_what_is_no_http_request_head_is_a_bad_request(raw):
    with pytest.raises(BadRequest):
        _read(raw)


def test_a_frame_is_refused_without_waiting_for_more_bytes():
    with pytest.raises(BadRequest):
        _read(b"\x82", eof=False)


def test_too_many_headers_are_refused():
    lines = b"".join(b"X-%d: 1\r\n" % i for i in range(101))
    with pytest.raises(BadRequest, match="more than 100 headers"):
        parse_head(b"GET / HTTP/1.1\r\n" + lines + b"\r\n")


def test_the_gates_own_answers_close_the_connection():
    answer = response(HTTPStatus.UNAUTHORIZED, b"<!doctype html>x", (("A", "b"),))
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 401 Unauthorized") and b"Connection: close" in head
    assert (
        b"Content-Length: 16" in head
        and b"text/html" in head
        and b"A: b" in head
        and body == b"<!doctype html>x"
    )
