"""The console in a real browser (Debian's Chromium through Playwright): the page loads, a
person takes control, runs an acquisition, labels an arrow, and sees the status change."""

import shutil

import numpy as np
import pytest

from houston.server.console.app import ConsoleApp
from houston.server.console.session import ConsoleConfig, ConsoleSession
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld
from tests.conftest import free_port

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        shutil.which("chromium") is None, reason="Debian's chromium is not installed (.ci/run installs it)"
    ),
]


def test_acquire_and_label_from_the_browser(tmp_path):
    from playwright.sync_api import sync_playwright

    world = SimWorld()
    world.reset(15, seed=15)
    session = ConsoleSession(
        sim_rig(world),
        ConsoleConfig(method="open_loop", demos=tmp_path / "demos"),
    )
    app = ConsoleApp(session, port=free_port())
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=CHROMIUM,
                args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
            )
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(app.url)
            page.get_by_text("control: nobody").wait_for(timeout=30_000)
            page.get_by_role("button", name="Take control").click()
            page.get_by_text("control: browser").wait_for(timeout=10_000)
            page.get_by_role("button", name="Acquire").click()
            page.get_by_text("acquire: done").wait_for(timeout=90_000)
            page.get_by_role("tab", name="Label").click()
            page.get_by_role("button", name="→").click()
            page.get_by_text("PSM2 x: 1").wait_for(timeout=30_000)
            shot = page.screenshot(path=str(tmp_path / "console.png"))
            browser.close()
        assert session.dataset.entries()[-1]["axis"] == "x"
        import cv2

        image = cv2.imdecode(np.frombuffer(shot, np.uint8), cv2.IMREAD_COLOR)
        assert image.shape[:2] == (800, 1280) and image.std() > 10  # not a blank page
    finally:
        session.close()
        app.close()
        world.close()
