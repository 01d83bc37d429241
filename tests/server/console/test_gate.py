"""The sign-in gate off loopback, on 127.0.0.2 standing in for another machine: HTTP and websocket
refused before viser sees them, a message before sign-in reaching nothing, the token URL and the
cookie serving the page and the websocket, a viewer's presses changing nothing, failed sign-ins
logged and rate-limited, TLS, and no open port off loopback."""

import logging
import shutil
import socket
import ssl
import subprocess
import time

import pytest
import viser
import websockets.sync.client
from websockets.exceptions import InvalidStatus
from websockets.typing import Subprotocol

from houston.core.errors import HoustonError
from houston.server.bench.signin_client import (
    client_frame,
    exchange,
    form_head,
    page_head,
    press_message,
    served,
    status_of,
    upgrade_head,
)
from houston.server.console.access import Access, TlsFiles
from houston.server.console.assets import load_assets
from houston.server.console.credentials import Credentials
from houston.server.console.driver import ConsoleDriver
from houston.server.console.gate import SIGN_IN_PATH, SignInGate
from houston.server.console.signin_limit import SignInLimit
from houston.server.console.viser_server import serve_page

HOST = "127.0.0.2"  # the "other machine" (Linux routes all of 127/8 to lo)
SUBPROTOCOL = Subprotocol(f"viser-v{viser.__version__}")


class Page:
    """A viser page behind the gate on HOST with a button and a checkbox, their callbacks counted."""

    def __init__(self, access: Access) -> None:
        assert access.credentials is not None and access.credentials.viewer is not None
        self.credentials = access.credentials
        self.viewer = access.credentials.viewer
        self.server, gate = serve_page(load_assets(), HOST, 0, "test", access)
        assert gate is not None
        self.gate: SignInGate = gate
        self.presses: list[int | None] = []
        self.toggles: list[bool] = []
        self.button = self.server.gui.add_button("Press me")
        self.button.on_click(lambda e: self.presses.append(e.client_id))
        self.checkbox = self.server.gui.add_checkbox("Tick me", False)
        self.checkbox.on_update(lambda e: self.toggles.append(self.checkbox.value))

    def send(self, data: bytes, source: str | None = None, more: bytes = b"") -> bytes:
        return exchange(HOST, self.gate.port, data, source, more=more)

    def url(self, secret: str) -> str:
        return f"{self.gate.url}/?token={secret}"

    def close(self) -> None:
        self.gate.close()
        self.server.stop()


@pytest.fixture(scope="module")
def page():
    # A high limit: these tests fail sign-ins from 127.0.0.1 and must not lock it out.
    made = Page(Access(Credentials.generate(), limit=SignInLimit(failures=10_000)))
    yield made
    made.close()


def _body(answer: bytes) -> bytes:
    return answer.partition(b"\r\n\r\n")[2]


@pytest.mark.parametrize(
    "target", ["/", "/index.html", "/assets/index.js", "/no/such/path?x=1", SIGN_IN_PATH]
)
def test_http_without_the_credential_is_refused_with_nothing_of_viser(page, target):
    answer = page.send(page_head(HOST, page.gate.port, target))
    assert status_of(answer) == 401 and not served(answer)
    assert b"Sign in" in _body(answer)  # the gate's own sign-in page, no byte of viser's


def test_a_websocket_without_or_with_a_wrong_credential_is_refused(page):
    url = f"ws://{HOST}:{page.gate.port}/"
    for extra in ({}, {"Cookie": f"{page.gate.cookie_name}=not-a-session"}):
        with pytest.raises(InvalidStatus) as refused:
            websockets.sync.client.connect(url, subprotocols=[SUBPROTOCOL], additional_headers=extra)
        assert refused.value.response.status_code == 401
    with pytest.raises(InvalidStatus) as refused:
        websockets.sync.client.connect(url + "?token=wrong-token-123", subprotocols=[SUBPROTOCOL])
    assert refused.value.response.status_code == 401
    assert b"viser" not in refused.value.response.body.lower()


def test_a_websocket_opened_by_another_sites_page_is_refused_even_signed_in(page):
    origin = ("Origin: http://evil.example",)
    answer = page.send(upgrade_head(HOST, page.gate.port, f"/?token={page.credentials.operator}", origin))
    assert status_of(answer) == 403 and not served(answer)


def test_a_message_before_sign_in_reaches_nothing(page):
    uuid = _uuid(page)
    press = client_frame(press_message(uuid))
    piped = sum(page.gate.counts.admitted.values())
    assert status_of(page.send(press)) == 400  # a frame first: not HTTP, closed at once
    assert status_of(page.send(upgrade_head(HOST, page.gate.port), more=press)) == 401
    assert status_of(page.send(upgrade_head(HOST, page.gate.port) + press)) == 401
    assert status_of(page.send(b"\x00garbage\r\n\r\n")) == 400
    time.sleep(0.5)
    assert page.presses == [] and sum(page.gate.counts.admitted.values()) == piped


def _uuid(page: Page) -> str:
    """The button's uuid, as a signed-in operator's page has it."""
    driver = ConsoleDriver(page.url(page.credentials.operator))
    try:
        driver.wait_for(lambda: driver.has("Press me"), "the button", 20)
        return str(driver.element("Press me")["uuid"])
    finally:
        driver.close()


def test_the_token_url_signs_in_with_a_cookie_that_serves_page_and_websocket(page):
    answer = page.send(page_head(HOST, page.gate.port, f"/?a=1&token={page.credentials.operator}"))
    assert status_of(answer) == 303
    head = answer.partition(b"\r\n\r\n")[0].decode()
    assert "Location: /?a=1" in head and page.credentials.operator not in head.partition("Location")[2]
    cookie_line = next(line for line in head.splitlines() if line.startswith("Set-Cookie: "))
    assert "HttpOnly" in cookie_line and "SameSite=Strict" in cookie_line
    cookie = cookie_line.removeprefix("Set-Cookie: ").split(";")[0]
    page_answer = page.send(page_head(HOST, page.gate.port, "/", (f"Cookie: {cookie}",)))
    assert status_of(page_answer) == 200 and b"<html" in page_answer
    with websockets.sync.client.connect(
        f"ws://{HOST}:{page.gate.port}/", subprotocols=[SUBPROTOCOL], additional_headers={"Cookie": cookie}
    ) as ws:
        assert isinstance(ws.recv(timeout=20), bytes)  # viser's first frame


def test_an_operator_presses_and_a_viewers_presses_change_nothing(page):
    before = len(page.presses)
    viewer = ConsoleDriver(page.url(page.viewer))
    operator = ConsoleDriver(page.url(page.credentials.operator))
    try:
        viewer.wait_for(lambda: viewer.has("Tick me"), "the page", 20)
        for _ in range(20):
            viewer.click("Press me")
        viewer.set("Tick me", True)
        operator.click("Press me")
        operator.wait_for(lambda: len(page.presses) > before, "the operator's press", 10)
        time.sleep(0.5)
        assert len(page.presses) == before + 1 and page.toggles == [] and page.checkbox.value is False
    finally:
        viewer.close()
        operator.close()
    assert page.gate.counts.viewer_dropped >= 21


def test_failed_sign_ins_are_one_line_each_and_lock_the_address_out(page, caplog):
    access = Access(page.credentials, limit=SignInLimit(failures=3, window_s=60, lockout_s=60))
    gate = SignInGate(access, HOST, 0, page.server.get_port())
    wrong = page_head(HOST, gate.port, "/?token=wrong-token-123")
    try:
        with caplog.at_level(logging.WARNING, logger="houston.server.console.gate"):
            statuses = [status_of(exchange(HOST, gate.port, wrong, "127.0.0.3")) for _ in range(3)]
            form = form_head(HOST, gate.port, SIGN_IN_PATH, "wrong-password-1")
            statuses.append(status_of(exchange(HOST, gate.port, form, "127.0.0.3")))
        right = page_head(HOST, gate.port, f"/?token={page.credentials.operator}")
        assert statuses == [401, 401, 401, 429]
        assert status_of(exchange(HOST, gate.port, right, "127.0.0.3")) == 429  # locked: unchecked
        assert status_of(exchange(HOST, gate.port, right, "127.0.0.4")) == 303  # another address
        lines = [r.getMessage() for r in caplog.records]
        assert len(lines) == 3 and all("failed sign-in from 127.0.0.3" in line for line in lines)
        assert "refused for 60 s" in lines[-1] and all(r.exc_info is None for r in caplog.records)
        assert all(page.credentials.operator not in line for line in lines)
    finally:
        gate.close()


def test_the_sign_in_form_signs_in_with_a_password(page):
    answer = page.send(form_head(HOST, page.gate.port, SIGN_IN_PATH, page.viewer))
    assert status_of(answer) == 303 and b"Location: /" in answer and b"Set-Cookie: houston-" in answer


def test_off_loopback_without_a_credential_nothing_listens():
    probe = socket.socket()
    probe.bind((HOST, 0))
    port = probe.getsockname()[1]
    probe.close()
    with pytest.raises(HoustonError, match=f"refusing to serve on {HOST} without sign-in"):
        serve_page(load_assets(), HOST, port, "test", None)
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection((HOST, port), timeout=2)


def test_a_taken_port_is_an_error_naming_it(page):
    with pytest.raises(HoustonError, match=f"cannot serve on {HOST} port {page.gate.port}"):
        SignInGate(Access(page.credentials), HOST, page.gate.port, page.server.get_port())


@pytest.mark.skipif(shutil.which("openssl") is None, reason="openssl makes the test certificate")
def test_tls_with_the_labs_certificate(tmp_path):
    cert, key = tmp_path / "cert.pem", tmp_path / "key.pem"
    new_certificate = ("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", f"/CN={HOST}")
    subprocess.run(
        [
            "openssl",
            *new_certificate,
            "-addext",
            f"subjectAltName=IP:{HOST}",
            "-keyout",
            str(key),
            "-out",
            str(cert),
        ],
        check=True,
        capture_output=True,
    )
    tls_page = Page(Access(Credentials.generate(), TlsFiles(cert, key)))
    client = ssl.create_default_context(cafile=str(cert))
    port = tls_page.gate.port
    try:
        assert tls_page.gate.url.startswith("https://")
        assert status_of(exchange(HOST, port, page_head(HOST, port), tls=client)) == 401
        signed_in = exchange(
            HOST, port, page_head(HOST, port, f"/?token={tls_page.credentials.operator}"), tls=client
        )
        assert status_of(signed_in) == 303 and b"; Secure" in signed_in
        cookie = signed_in.split(b"Set-Cookie: ")[1].split(b";")[0].decode()
        answer = exchange(HOST, port, page_head(HOST, port, "/", (f"Cookie: {cookie}",)), tls=client)
        assert status_of(answer) == 200 and b"<html" in answer
        assert not served(exchange(HOST, port, page_head(HOST, port)))  # plain http: nothing
    finally:
        tls_page.close()


def test_a_certificate_and_key_that_do_not_load_are_one_line(tmp_path):
    (tmp_path / "c.pem").write_text("not a certificate")
    (tmp_path / "k.pem").write_text("not a key")
    with pytest.raises(HoustonError, match="cannot be loaded together"):
        TlsFiles(tmp_path / "c.pem", tmp_path / "k.pem")
