"""Signing in to the console off loopback (127.0.0.2, the "other machine") in a real browser
(Debian's Chromium through Playwright): without a credential only the sign-in page shows; the
operator's printed URL opens the console (the token traded for a cookie, the address bar clean)
and takes control; a viewer, signed in through the form in another browser profile, watches the
same console and its clicks change nothing."""

import pytest

from houston.server.console.access import Access
from houston.server.console.app import ConsoleApp
from houston.server.console.chromium import (
    CHROMIUM_ARGS,
    PAGE_TIMEOUT_MS,
    VIEWPORT,
    chromium_path,
    wait_for_visible,
)
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.credentials import Credentials
from houston.server.console.headless import HeadlessConsole
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        chromium_path() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
    ),
]

HOST = "127.0.0.2"


def test_sign_in_as_operator_by_url_and_as_viewer_by_form(tmp_path):
    from playwright.sync_api import sync_playwright

    world = SimWorld()
    session = HeadlessConsole(sim_rig(world), ConsoleConfig(method="open_loop", demos=tmp_path / "demos"))
    credentials = Credentials.generate()
    app = ConsoleApp(session, host=HOST, port=0, access=Access(credentials))
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
            stranger = browser.new_page(viewport=VIEWPORT)
            answer = stranger.goto(app.url)
            assert answer is not None and answer.status == 401
            assert "viser" not in stranger.content().lower()
            wait_for_visible(stranger.get_by_role("button", name="Sign in"), 10_000)

            operator = browser.new_context(viewport=VIEWPORT).new_page()
            operator.goto(f"{app.url}/?token={credentials.operator}")
            assert "token" not in operator.url
            wait_for_visible(operator.get_by_text("control: nobody"), PAGE_TIMEOUT_MS)
            operator.get_by_role("button", name="Take control").click()
            wait_for_visible(operator.get_by_text("control: browser"), 20_000)

            viewer = browser.new_context(viewport=VIEWPORT).new_page()
            viewer.goto(app.url)
            viewer.get_by_label("Secret").fill(credentials.viewer or "")
            viewer.get_by_role("button", name="Sign in").click()
            wait_for_visible(viewer.get_by_text("control: browser"), PAGE_TIMEOUT_MS)
            holder = app.lock.holder
            viewer.get_by_role("button", name="Release control").click()
            viewer.get_by_role("button", name="Stop").click()
            viewer.wait_for_timeout(1500)
            assert app.lock.holder == holder
            assert viewer.get_by_text("stop requested").count() == 0
            browser.close()
    finally:
        session.close()
        app.close()
        world.close()
