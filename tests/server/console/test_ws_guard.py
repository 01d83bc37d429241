"""The websocket guard: messages no viser client sends (random bytes, msgpack that is not a viser
message, a text frame, values of the wrong kind) and connections that never become websockets (a
bare TCP connect, garbage instead of HTTP) leave no traceback on the console's stderr, only a
short line, and the console keeps serving; a failure in our own code keeps its traceback."""

import asyncio
import logging
import os
import signal
import socket
import subprocess
import sys
import time

import pytest
import viser
import websockets
from websockets.typing import Subprotocol

from houston.core.errors import ConfigError
from houston.server.bench.faults.websocket_abuse import undecodable_messages
from houston.server.console.driver import ConsoleDriver
from houston.server.console.ws_guard import (
    UndecodableMessages,
    from_viser_intake,
    install_ws_guard,
    malformed_connection,
)


def _send_each(url: str, messages: list[bytes | str]) -> None:
    """Each message on a connection of its own (the server may close it)."""

    async def run() -> None:
        protocol = [Subprotocol(f"viser-v{viser.__version__}")]
        for message in messages:
            try:
                async with websockets.connect(
                    url.replace("http://", "ws://"), subprotocols=protocol, max_size=None
                ) as ws:
                    await ws.send(message)
                    await asyncio.sleep(0.2)
            except (OSError, websockets.WebSocketException):
                pass

    asyncio.run(run())


def _input_uuid(url: str, label: str) -> str:
    """The uuid of the GUI input labelled `label` on the viser server at `url`."""
    client = ConsoleDriver(url)
    try:
        client.wait_for(lambda: client.has(label), f"the input {label!r}", 30)
        return str(client.element(label)["uuid"])
    finally:
        client.close()


def _traceback_through(module: str, function: str, inner):
    """The traceback of `inner()` raising when called from `function` of a module named `module`."""
    namespace = {"__name__": module, "inner": inner}
    exec(f"def {function}():\n    inner()\n", namespace)
    try:
        namespace[function]()
    except Exception as exc:
        return exc.__traceback__
    raise AssertionError("inner() did not raise")


def _bad_message():
    raise ValueError("invalid literal")


def _our_bug():
    from houston.server.console.console_config import ConsoleConfig

    ConsoleConfig(method="no such method")  # raises inside HOUSTON's code


def test_a_failure_in_viser_intake_alone_is_a_bad_message_one_through_our_code_a_bug():
    assert from_viser_intake(_traceback_through("viser.infra._infra", "_message_consumer", _bad_message))
    assert from_viser_intake(
        _traceback_through("viser.infra._infra", "_handle_incoming_message", _bad_message)
    )
    with pytest.raises(ConfigError):
        _our_bug()
    assert not from_viser_intake(_traceback_through("viser.infra._infra", "_message_consumer", _our_bug))
    assert not from_viser_intake(_traceback_through("viser._gui_api", "_handle_other", _bad_message))
    assert not from_viser_intake(None)


def _record(tb) -> logging.LogRecord:
    error = ValueError("invalid literal")
    return logging.LogRecord(
        "websockets.server",
        logging.ERROR,
        __file__,
        1,
        "connection handler failed",
        (),
        (ValueError, error, tb),
    )


def test_bad_messages_are_dropped_and_counted_in_one_line_per_interval(caplog):
    guard = UndecodableMessages(every_s=3600.0)
    tb = _traceback_through("viser.infra._infra", "_message_consumer", _bad_message)
    with caplog.at_level(logging.WARNING, logger="houston.server.console.ws_guard"):
        assert [guard.filter(_record(tb)) for _ in range(5)] == [False] * 5
        assert [r.getMessage() for r in caplog.records] == [
            "console: ignored 1 undecodable websocket message (last: ValueError: invalid literal)"
        ]
        guard.report()
        guard.report()  # nothing new: no line
    assert guard.ignored == 5
    assert caplog.records[-1].getMessage().startswith("console: ignored 4 undecodable websocket messages")
    assert len(caplog.records) == 2
    bug = _traceback_through("viser.infra._infra", "_message_consumer", _our_bug)
    assert guard.filter(_record(bug)) and guard.filter(_record(None))  # left alone


def _handshake_failure() -> websockets.exceptions.InvalidMessage:
    try:
        try:
            raise EOFError("connection closed while reading HTTP request line")
        except EOFError as eof:
            raise websockets.exceptions.InvalidMessage("did not receive a valid HTTP request") from eof
    except websockets.exceptions.InvalidMessage as error:
        return error


def test_a_connection_that_never_became_a_websocket_is_one_line_per_interval(caplog):
    error = _handshake_failure()
    assert malformed_connection(error) and not malformed_connection(ValueError("x"))
    guard = UndecodableMessages(every_s=3600.0)
    record = logging.LogRecord(
        "websockets.server",
        logging.ERROR,
        __file__,
        1,
        "opening handshake failed",
        (),
        (type(error), error, None),
    )
    with caplog.at_level(logging.WARNING, logger="houston.server.console.ws_guard"):
        assert [guard.filter(record) for _ in range(3)] == [False] * 3
        guard.report()
    assert guard.malformed == 3 and guard.ignored == 0
    last = "(last: EOFError: connection closed while reading HTTP request line)"
    assert [r.getMessage() for r in caplog.records] == [
        f"console: closed 1 malformed connection {last}",
        f"console: closed 2 malformed connections {last}",
    ]


def test_a_bare_tcp_connect_to_a_guarded_server_logs_no_traceback(caplog):
    guard = install_ws_guard()
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    before = guard.malformed
    try:
        with caplog.at_level(logging.WARNING):
            socket.create_connection(("127.0.0.1", server.get_port())).close()
            with socket.create_connection(("127.0.0.1", server.get_port())) as garbage:
                garbage.sendall(b"not http\r\n\r\n")
            end = time.monotonic() + 30
            while guard.malformed - before < 2 and time.monotonic() < end:
                time.sleep(0.05)
    finally:
        server.stop()
    assert guard.malformed - before == 2
    assert not [r for r in caplog.records if r.exc_info], [r.getMessage() for r in caplog.records]


@pytest.mark.slow
def test_a_viser_server_with_the_guard_logs_no_traceback_for_undecodable_messages(caplog):
    guard = install_ws_guard()
    assert install_ws_guard() is guard  # once per process
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    server.gui.add_number("Configuration", 0, min=0, max=27, step=1)
    url = f"http://127.0.0.1:{server.get_port()}"
    before = guard.ignored
    try:
        with caplog.at_level(logging.WARNING):
            _send_each(url, undecodable_messages(_input_uuid(url, "Configuration")))
    finally:
        server.stop()
    assert guard.ignored - before >= 5
    assert not [r for r in caplog.records if r.exc_info], [r.getMessage() for r in caplog.records]


@pytest.mark.bus
@pytest.mark.slow
def test_a_console_sent_undecodable_messages_prints_no_traceback_and_still_serves(tmp_path):
    stderr = (tmp_path / "stderr.txt").open("w+")
    env = dict(os.environ, XDG_DATA_HOME=str(tmp_path))
    cmd = [sys.executable, "-m", "houston.server.cli", "console", "--port", "0", "--demos", str(tmp_path)]
    proc = subprocess.Popen(cmd, env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=stderr, text=True)
    try:
        assert proc.stdout is not None
        line = ""
        while "HOUSTON console on" not in line and proc.poll() is None:
            line = proc.stdout.readline()
        url = line.split(" on ", 1)[1].split()[0]
        _send_each(url, undecodable_messages(_input_uuid(url, "Configuration")))
        after = ConsoleDriver(url)
        try:
            after.wait_for_text("control: nobody")  # still serving
        finally:
            after.close()
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(10)
    stderr.seek(0)
    text = stderr.read()
    assert "Traceback" not in text, text
    assert "console: ignored 1 undecodable websocket message" in text, text
