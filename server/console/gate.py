"""The sign-in gate: HOUSTON's own socket on the public host and port, in front of a viser server
bound on 127.0.0.1 at a private port, so that nothing reaches viser before it signed in.

viser 1.1.1 serves its page and its websocket on one port through the `websockets` library, and
its request hook is a closure inside the server thread: there is no clean place inside it to ask
for a credential. The gate reads each connection's request head itself (`http_head`) and decides:

- a sign-in: `?token=SECRET` on a page's URL (the URLs the console prints), or the sign-in form
  (POST to SIGN_IN_PATH, the password file's secrets): answered with a session cookie (HttpOnly,
  SameSite=Strict, Secure under TLS, named after the port) and a redirect to the clean URL;
- a request with the session cookie, or a websocket upgrade with the cookie or `?token=` (a
  script's client): admitted with that role; its head and all that follows are piped to viser;
- anything else: answered by the gate and closed, viser never sees it: no credential, 401 and
  the sign-in page (no byte of viser's); a wrong one, 401 and one log line; a websocket upgrade
  whose Origin is another site, 403; after SignInLimit's failures from one address, 429 to every
  sign-in from it for a while; bytes that are not an HTTP request head, closed at once.

A viewer's websocket passes through `viewer_frames.ViewerFrames`: viser receives its camera and
nothing it could press. One request per connection (viser's HTTP answers close it): a page
request's head alone goes on, nothing the client sends after it.
"""

from __future__ import annotations

import asyncio
import hmac
import logging
import secrets
import ssl
import string
import threading
from dataclasses import dataclass, field
from http import HTTPStatus
from urllib.parse import parse_qs

from houston.core.errors import HoustonError
from houston.server.console.access import Access
from houston.server.console.assets import web_assets_root
from houston.server.console.credentials import ROLES, Credentials, Role
from houston.server.console.http_head import (
    MAX_HEAD_BYTES,
    BadRequest,
    RequestHead,
    read_body,
    read_head,
    response,
)
from houston.server.console.signin_limit import SignInLimiter
from houston.server.console.viewer_frames import ViewerFrames, ViewerProtocolError

__all__ = [
    "CLOSE_WITHIN_S",
    "HEAD_TIMEOUT_S",
    "LINGER_S",
    "MAX_CONNECTIONS",
    "SIGN_IN_PAGE",
    "SIGN_IN_PATH",
    "TOKEN_PARAM",
    "UPSTREAM_HOST",
    "GateCounts",
    "SignInGate",
]

log = logging.getLogger(__name__)

# Where viser listens behind the gate (a private port on this machine's loopback).
UPSTREAM_HOST = "127.0.0.1"
# The query parameter of a sign-in URL, and the sign-in form's path (POST: the secret).
TOKEN_PARAM = "token"
SIGN_IN_PATH = "/_houston/sign-in"
SIGN_IN_PAGE = "signin.html"  # in web_assets/
# Seconds a connection may take to send its request head (and the form its body).
HEAD_TIMEOUT_S = 10.0
# Most connections the gate holds at once (a browser keeps a few); more are closed at once.
MAX_CONNECTIONS = 256
# The most `close` waits (s) for the gate's thread.
CLOSE_WITHIN_S = 1.0
# Seconds the gate reads (and drops) what a refused client still sends before it closes.
LINGER_S = 0.5
_CHUNK = 64 * 1024
_SESSION_BYTES = 32
_LOCKED_NOTE = "too many failed sign-ins: wait a minute"
_WRONG_NOTE = "that secret signs nobody in"
_PAGE_POLICY = "default-src 'none'; style-src 'unsafe-inline'; form-action 'self'"


@dataclass
class GateCounts:
    """What the gate did since it started (read by benches and tests)."""

    admitted: dict[Role, int] = field(default_factory=lambda: dict.fromkeys(ROLES, 0))
    signed_in: int = 0  # sign-ins answered with a session cookie and a redirect
    refused: int = 0  # answered by the gate itself with 401, 403 or 429
    failed: int = 0  # wrong credentials (each logged)
    locked_out: int = 0  # refused unchecked while their address was locked out
    malformed: int = 0  # closed: no HTTP request head
    viewer_dropped: int = 0  # viewer messages kept from viser (counted as each connection ends)


class SignInGate:
    """The gate on `host`:`port` (0: any free port) in front of viser on UPSTREAM_HOST:`upstream_port`,
    admitting what `access` allows; `title` and `color` ("#rrggbb") brand the sign-in page. Runs on
    its own thread and event loop; `close` stops it."""

    def __init__(
        self,
        access: Access,
        host: str,
        port: int,
        upstream_port: int,
        title: str = "HOUSTON",
        color: str = "#0e7c86",
    ) -> None:
        if access.credentials is None:
            raise HoustonError("a sign-in gate needs credentials")
        self.credentials: Credentials = access.credentials
        self.access = access
        self.host = host
        self.counts = GateCounts()
        self._upstream_port = upstream_port
        self._limiter = SignInLimiter(access.limit)
        self._sessions = {role: secrets.token_urlsafe(_SESSION_BYTES) for role in self.credentials.by_role()}
        self._page = string.Template(web_assets_root().joinpath(SIGN_IN_PAGE).read_text(encoding="utf-8"))
        self._title, self._color = title, color
        self._tasks: set[asyncio.Task[None]] = set()
        context = access.tls.context() if access.tls is not None else None  # a bad pair fails here
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(
            target=self._loop.run_forever, name="houston-sign-in-gate", daemon=True
        )
        self._thread.start()
        try:
            self._server = asyncio.run_coroutine_threadsafe(self._listen(port, context), self._loop).result()
        except OSError as exc:
            self._stop_loop()
            raise HoustonError(
                f"cannot serve on {host} port {port}: {exc.strerror or exc}; choose another with --port"
                " (--port 0: any free port)"
            ) from None
        self.port = int(self._server.sockets[0].getsockname()[1])
        self.cookie_name = f"houston-{self.port}"

    async def _listen(self, port: int, context: ssl.SSLContext | None) -> asyncio.Server:
        return await asyncio.start_server(
            self._connection,
            self.host,
            port,
            limit=MAX_HEAD_BYTES,
            ssl=context,
            ssl_handshake_timeout=HEAD_TIMEOUT_S if context is not None else None,
            reuse_address=True,
        )

    @property
    def url(self) -> str:
        """The page's address, without credentials."""
        scheme = "https" if self.access.tls is not None else "http"
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{scheme}://{host}:{self.port}"

    def sign_in_lines(self) -> list[str]:
        """What to print so that people can sign in: each role's URL with its generated token, or
        where the password file's secrets are typed."""
        if not self.credentials.generated:
            roles = " or ".join(self.credentials.by_role())
            return [f"sign in at {self.url} with the {roles} secret of {self.credentials.source}"]
        said = {"operator": "operator (acts, takes control)", "viewer": "viewer (watches, presses nothing)"}
        return [f"{said[r]}: {self.url}/?{TOKEN_PARAM}={s}" for r, s in self.credentials.by_role().items()]

    # ------------------------------------------------------------------ one connection
    async def _connection(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._tasks.add(task)
        try:
            if len(self._tasks) <= MAX_CONNECTIONS:
                await self._serve(reader, writer)
        except (OSError, TimeoutError, ssl.SSLError, asyncio.IncompleteReadError):
            pass  # the other side went away, or the TLS broke: nothing to tell anyone
        finally:
            self._tasks.discard(task)
            writer.close()

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        peer = writer.get_extra_info("peername")
        address = str(peer[0]) if isinstance(peer, tuple) else "unknown"
        try:
            head = await asyncio.wait_for(read_head(reader), HEAD_TIMEOUT_S)
        except BadRequest:
            self.counts.malformed += 1
            writer.write(response(HTTPStatus.BAD_REQUEST, b"not an HTTP request\n"))
            await _linger(reader, writer)
            return
        if head.path == SIGN_IN_PATH:
            await self._sign_in_form(head, address, reader, writer)
            return
        role = self._admit(head, address, writer)
        if role is None:
            await _linger(reader, writer)
        else:
            await self._pipe(head, role, reader, writer)

    def _admit(self, head: RequestHead, address: str, writer: asyncio.StreamWriter) -> Role | None:
        """The role `head` is admitted as; None once the refusal (or sign-in redirect) is written."""
        token, cookie = head.query(TOKEN_PARAM), head.cookie(self.cookie_name) or None
        origin = head.header("origin")
        if head.is_upgrade and origin is not None and origin.partition("://")[2] != head.header("host"):
            self._refuse(writer, HTTPStatus.FORBIDDEN, head, "a websocket from another site's page")
            log.warning(
                "console: refused a websocket from %s opened by another site's page (%s)", address, origin
            )
            return None
        if token is None and cookie is None:
            self._refuse(writer, HTTPStatus.UNAUTHORIZED, head, "")
            return None
        if self._limiter.locked(address):
            self.counts.locked_out += 1
            self._refuse(writer, HTTPStatus.TOO_MANY_REQUESTS, head, _LOCKED_NOTE)
            return None
        role = self.credentials.role_of(token) if token is not None else self._session_role(cookie or "")
        if role is None:
            self._failed(address, "a wrong token" if token is not None else "a cookie of no session")
            self._refuse(writer, HTTPStatus.UNAUTHORIZED, head, _WRONG_NOTE, clear=cookie is not None)
            return None
        if token is not None and not head.is_upgrade and head.method in ("GET", "HEAD"):
            self._signed_in(writer, role, head.without_query(TOKEN_PARAM))
            return None
        return role

    def _session_role(self, cookie: str) -> Role | None:
        found: Role | None = None
        for role, session in self._sessions.items():
            if hmac.compare_digest(cookie.encode("utf-8", "surrogateescape"), session.encode()):
                found = role
        return found

    async def _sign_in_form(
        self, head: RequestHead, address: str, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        if head.method != "POST":
            self._refuse(writer, HTTPStatus.UNAUTHORIZED, head, "")
        elif self._limiter.locked(address):
            self.counts.locked_out += 1
            self._refuse(writer, HTTPStatus.TOO_MANY_REQUESTS, head, _LOCKED_NOTE)
        else:
            try:
                body = await asyncio.wait_for(read_body(reader, head), HEAD_TIMEOUT_S)
            except BadRequest:
                body = b""
            secret = parse_qs(body.decode("utf-8", "replace")).get("secret", [""])[0]
            role = self.credentials.role_of(secret)
            if role is None:
                self._failed(address, "a wrong password")
                self._refuse(writer, HTTPStatus.UNAUTHORIZED, head, _WRONG_NOTE)
            else:
                self._signed_in(writer, role, "/")
        await _linger(reader, writer)

    def _failed(self, address: str, what: str) -> None:
        """Count and log (one line) a failed sign-in from `address`."""
        self.counts.failed += 1
        recent = self._limiter.recent_failures(address) + 1
        locked = self._limiter.fail(address)
        limit = self.access.limit
        then = f"; sign-ins from it refused for {limit.lockout_s:.0f} s" if locked else ""
        log.warning(
            "console: failed sign-in from %s: %s (%d in %.0f s)%s",
            address,
            what,
            recent,
            limit.window_s,
            then,
        )

    def _signed_in(self, writer: asyncio.StreamWriter, role: Role, location: str) -> None:
        """A session cookie for `role` and a redirect to `location`."""
        self.counts.signed_in += 1
        secure = "; Secure" if self.access.tls is not None else ""
        cookie = f"{self.cookie_name}={self._sessions[role]}; Path=/; HttpOnly; SameSite=Strict{secure}"
        headers = (("Location", location), ("Set-Cookie", cookie), ("Referrer-Policy", "no-referrer"))
        writer.write(response(HTTPStatus.SEE_OTHER, b"", headers))

    def _refuse(
        self,
        writer: asyncio.StreamWriter,
        status: HTTPStatus,
        head: RequestHead,
        note: str,
        clear: bool = False,
    ) -> None:
        """Answer `head` with `status` and the sign-in page (a page request) or one line; `clear`:
        drop the cookie the browser sent."""
        self.counts.refused += 1
        headers: list[tuple[str, str]] = [("X-Frame-Options", "DENY")]
        if clear:
            headers.append(
                ("Set-Cookie", f"{self.cookie_name}=; Path=/; Max-Age=0; HttpOnly; SameSite=Strict")
            )
        if status == HTTPStatus.TOO_MANY_REQUESTS:
            headers.append(("Retry-After", f"{self.access.limit.lockout_s:.0f}"))
        if head.method == "GET" and not head.is_upgrade:
            body = self._page.substitute(title=self._title, note=note, action=SIGN_IN_PATH, color=self._color)
            headers.append(("Content-Security-Policy", _PAGE_POLICY))
            writer.write(response(status, body.encode(), tuple(headers)))
        else:
            writer.write(
                response(status, f"sign in first: {note or status.phrase}\n".encode(), tuple(headers))
            )

    async def _pipe(
        self, head: RequestHead, role: Role, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
    ) -> None:
        """`head` and, for a websocket, what follows both ways, between the client and viser."""
        try:
            up_reader, up_writer = await asyncio.wait_for(
                asyncio.open_connection(UPSTREAM_HOST, self._upstream_port), HEAD_TIMEOUT_S
            )
        except (OSError, TimeoutError):
            writer.write(response(HTTPStatus.BAD_GATEWAY, b"the console is not answering\n"))
            return
        self.counts.admitted[role] += 1
        try:
            up_writer.write(head.raw)
            if not head.is_upgrade:
                await _copy(up_reader, writer)  # viser answers and closes; the client says no more
                return
            frames = ViewerFrames() if role == "viewer" else None
            copies = {
                asyncio.create_task(_copy(reader, up_writer, frames)),
                asyncio.create_task(_copy(up_reader, writer)),
            }
            _, pending = await asyncio.wait(copies, return_when=asyncio.FIRST_COMPLETED)
            for task in pending:
                task.cancel()
            await asyncio.gather(*copies, return_exceptions=True)
            if frames is not None:
                self.counts.viewer_dropped += frames.dropped
        finally:
            up_writer.close()

    # ------------------------------------------------------------------ stopping
    def close(self) -> None:
        """Stop listening, cut every connection, end the gate's thread (within CLOSE_WITHIN_S)."""
        if not self._loop.is_running():
            return
        try:
            asyncio.run_coroutine_threadsafe(self._shutdown(), self._loop).result(CLOSE_WITHIN_S / 2)
        except (TimeoutError, RuntimeError):
            pass
        self._stop_loop()

    async def _shutdown(self) -> None:
        self._server.close()
        tasks = list(self._tasks)
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)

    def _stop_loop(self) -> None:
        self._loop.call_soon_threadsafe(self._loop.stop)
        self._thread.join(CLOSE_WITHIN_S / 2)


async def _copy(
    source: asyncio.StreamReader, sink: asyncio.StreamWriter, frames: ViewerFrames | None = None
) -> None:
    """Bytes from `source` to `sink` until `source` ends (through `frames`, a viewer's, if given:
    a frame no browser sends ends it)."""
    try:
        while chunk := await source.read(_CHUNK):
            if frames is not None:
                chunk = frames.feed(chunk)
            if chunk:
                sink.write(chunk)
                await sink.drain()
    except (OSError, ViewerProtocolError):
        return


async def _linger(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    """Send what the gate answered, say no more, and read (to drop) what the client still sends
    for up to LINGER_S, so that closing does not reset the connection before the answer is read."""
    await writer.drain()
    if writer.can_write_eof():
        writer.write_eof()
    try:
        async with asyncio.timeout(LINGER_S):
            while await reader.read(_CHUNK):
                pass
    except (TimeoutError, OSError):
        return
