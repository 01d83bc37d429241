"""The console off loopback (127.0.0.2, the "other machine"), driven over its websocket: an operator
signs in with the printed URL and takes control; a viewer signed in with its own sees the same page
and its presses (Take control, Reset, Stop; a hotkey: `test_viewer_frames`) change nothing."""

import time

import pytest

from houston.server.console.access import Access
from houston.server.console.app import ConsoleApp
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.control_lock import control_label
from houston.server.console.credentials import Credentials
from houston.server.console.driver import ConsoleDriver
from houston.server.console.headless import HeadlessConsole
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

HOST = "127.0.0.2"


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    world = SimWorld()
    session = HeadlessConsole(
        sim_rig(world), ConsoleConfig(method="open_loop", demos=tmp_path_factory.mktemp("demos"))
    )
    app = ConsoleApp(session, host=HOST, port=0, access=Access(Credentials.generate()))
    yield app
    session.close()
    app.close()
    world.close()


def test_the_console_prints_a_url_per_role_and_serves_nothing_without_one(app):
    assert app.gate is not None and app.url.startswith(f"http://{HOST}:")
    lines = app.gate.sign_in_lines()
    assert len(lines) == 2 and lines[0].startswith("operator") and lines[1].startswith("viewer")
    assert all(f"{app.url}/?token=" in line for line in lines)
    with pytest.raises(Exception, match="401"):
        ConsoleDriver(app.url, timeout_s=10)


def test_a_viewer_sees_the_console_and_its_presses_change_nothing(app):
    credentials = app.gate.credentials
    viewer = ConsoleDriver(f"{app.url}/?token={credentials.viewer}")
    operator = ConsoleDriver(f"{app.url}/?token={credentials.operator}")
    try:
        viewer.wait_for_text("control: nobody")
        viewer.click("Take control")
        viewer.set("Configuration", 9)
        viewer.click("Reset")
        viewer.click("Stop")
        time.sleep(1.0)
        viewer.wait_for_text("control: nobody")
        assert not any("stop requested" in m or "configuration 9" in m for m in viewer.markdown())
        operator.click("Take control")
        operator.wait_for_text("control: browser")
        viewer.wait_for_text("control: browser")  # the viewer watches what the operator does
        holder = app.lock.holder
        viewer.click(control_label(holder))  # not even another's control: dropped
        operator.click("Stop")
        operator.wait_for_text("stop requested")
        assert app.lock.holder == holder
    finally:
        viewer.close()
        operator.close()
