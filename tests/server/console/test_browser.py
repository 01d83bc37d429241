"""The console in a real browser (Debian's Chromium through Playwright), as an operator uses it:
the page loads, a person takes control, acquires and presents the needle and sees it large
enough in the default view, runs a full handover over the bus and sees it, then labels an
arrow. One browser for all of it: Chromium drawing the view in software takes most of a core
while it shows the page."""

import numpy as np
import pytest

from houston.server.console.app import ConsoleApp
from houston.server.console.chromium import chromium_path, open_console_page, wait_for_visible
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.headless import HeadlessConsole
from tests.conftest import free_port

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        chromium_path() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
    ),
]


def _gold(image_bgr: np.ndarray) -> np.ndarray:
    """Where the fitted needle's gold tube shows (FITTED_NEEDLE_RGB under the view's shading)."""
    b, g, r = (image_bgr[..., i].astype(int) for i in range(3))
    return (r > 120) & (r - b > 80) & (g > 0.45 * r) & (g < 0.95 * r)


def _needle_pixels(image_bgr: np.ndarray) -> int:
    """Pixels of the fitted needle's gold tube."""
    return int(np.sum(_gold(image_bgr)))


def _needle_extent_px(image_bgr: np.ndarray) -> int:
    """The fitted needle's size on screen: the larger side of its gold pixels' box (px)."""
    rows, cols = np.nonzero(_gold(image_bgr))
    return 0 if len(rows) == 0 else int(max(np.ptp(rows), np.ptp(cols))) + 1


def _page_with_control(playwright, url: str):
    """(browser, page): the console at the supervising size, control taken."""
    browser, page = open_console_page(playwright, url, VIEWPORT)
    page.get_by_role("button", name="Take control").click()
    wait_for_visible(page.get_by_role("button", name="Release control (browser"), 10_000)
    return browser, page


# The supervising view's size, and how large the needle must show in it (issue 30).
VIEWPORT = {"width": 1400, "height": 900}
NEEDLE_MIN_PX = 80
# The cameras' row at the top of the Run tab is about this tall in the panel (px).
CAMERAS_PANEL_PX = 160


# Simulated seconds per wall second of the test's node: the arms' motions at the dVRK's
# trajectory limits are most of a handover's wall time, and this test is of the page, not of pace.
REALTIME_FACTOR = 4.0


@pytest.mark.bus
def test_a_full_handover_over_the_bus_then_a_label_from_the_browser(tmp_path):
    """As an operator does: take control, follow the needle, reset, full handover; the outcome
    reads the verdict and the needle is on screen; then an arrow on the Label tab records a label."""
    import cv2
    from playwright.sync_api import sync_playwright

    from houston.core.bench import load_bench_config
    from houston.server.bus.local_rig import local_sim_rig

    bus_rig = local_sim_rig(load_bench_config(), REALTIME_FACTOR)
    session = HeadlessConsole(bus_rig.rig, ConsoleConfig(demos=tmp_path / "demos"))
    app = ConsoleApp(session, port=free_port())
    try:
        with sync_playwright() as p:
            browser, page = _page_with_control(p, app.url)
            for close in page.locator(".mantine-Notification-closeButton").all():
                close.click()  # software WebGL's warning, orange
            panel_x = int(page.get_by_role("button", name="Stop").bounding_box()["x"]) - 20
            cameras = page.get_by_text("stereo left | overhead").bounding_box()
            assert cameras["y"] + CAMERAS_PANEL_PX <= VIEWPORT["height"], cameras  # no scrolling to see them
            before = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8), cv2.IMREAD_COLOR)
            page.get_by_label("Configuration", exact=True).fill("5")
            page.get_by_role("button", name="Reset").click()
            wait_for_visible(page.get_by_text("reset to configuration 5"), 60_000)
            page.get_by_role("button", name="Acquire").click()
            wait_for_visible(page.get_by_text("acquire: done"), 120_000)
            page.get_by_role("button", name="Present").click()  # face on to the stereo camera
            wait_for_visible(page.get_by_text("present: done"), 120_000)
            page.wait_for_timeout(1000)  # the last view update
            presented = cv2.imdecode(
                np.frombuffer(page.screenshot(path=str(tmp_path / "presented.png")), np.uint8),
                cv2.IMREAD_COLOR,
            )
            page.get_by_text("View", exact=True).first.click()
            page.get_by_text("Follow the needle").click()
            page.get_by_role("button", name="Full handover").click()
            wait_for_visible(page.get_by_text("handover 1/1:"), 180_000)
            page.wait_for_timeout(1000)  # the last view update
            outcome = page.get_by_text("handover 1/1:").inner_text()
            shot = page.screenshot(path=str(tmp_path / "handover.png"))
            page.get_by_role("tab", name="Label").click()
            receiver = session.receiver
            page.get_by_role("button", name="→").click()
            wait_for_visible(page.get_by_text(f"{receiver} x: 1"), 60_000)
            label_shot = page.screenshot(path=str(tmp_path / "label.png"))
            browser.close()
        entry = session.dataset.entries()[-1]
        assert (entry["axis"], entry["arm"]) == ("x", receiver), entry
        label_page = cv2.imdecode(np.frombuffer(label_shot, np.uint8), cv2.IMREAD_COLOR)
        assert label_page.shape[:2] == (900, 1400) and label_page.std() > 10  # not a blank page
        # The outcome is the handover's verdict, and it is the truth: done exactly when the
        # receiver holds the needle alone (the scorer's view; HOUSTON misses about one in ten).
        holders = bus_rig.rig.sim.ground_truth().holders
        assert outcome.startswith("handover 1/1: "), outcome
        assert ("handover 1/1: done" in outcome) == (tuple(holders) == ("PSM2",)), (outcome, holders)
        after = cv2.imdecode(np.frombuffer(shot, np.uint8), cv2.IMREAD_COLOR)
        view_before, view_after = before[:, :panel_x], after[:, :panel_x]  # the 3D view, not the panel
        assert _needle_pixels(view_before) < 20, _needle_pixels(view_before)  # no needle fitted yet
        assert _needle_pixels(view_after) > 50, _needle_pixels(view_after)
        # In the default view (before Follow), the needle is large enough to supervise.
        extent = _needle_extent_px(presented[:, :panel_x])
        assert extent >= NEEDLE_MIN_PX, extent
    finally:
        session.close()
        app.close()
        bus_rig.close()


def test_train_then_use_these_weights_from_the_browser(tmp_path, tiny_demos):
    """The teaching loop as a student closes it: Train on the Label tab (a tiny dataset), the new
    policies' held-out accuracy beside the ones in use, then Use these weights."""
    from playwright.sync_api import sync_playwright

    from houston.control.grasp_train_config import GraspTrainConfig
    from houston.sim.rig import sim_rig
    from houston.sim.world import SimWorld

    world = SimWorld()
    config = ConsoleConfig(
        demos=tiny_demos("PSM2"),
        trained_grasp=tmp_path / "grasp",
        training=GraspTrainConfig(members=2, threads=1),
    )
    session = HeadlessConsole(sim_rig(world), config)
    app = ConsoleApp(session, port=free_port())
    try:
        with sync_playwright() as p:
            browser, page = _page_with_control(p, app.url)
            page.get_by_role("tab", name="Label").click()
            page.get_by_label("Epochs", exact=True).fill("1")
            page.get_by_role("button", name="Train").click()
            wait_for_visible(page.get_by_text("pi_y: held-out accuracy"), 120_000)
            shown = page.get_by_text("pi_x: held-out accuracy").inner_text()
            page.get_by_role("button", name="Use these weights").click()
            folder = tmp_path / "grasp" / "0000"
            wait_for_visible(page.get_by_text(f"grasp policies in use: {folder}"), 60_000)
            browser.close()
        assert "(in use: " in shown, shown
        assert session.weights.grasp == folder
        assert (folder / "grasp_PSM2_x.onnx").is_file() and (folder / "grasp_PSM1_y.pt").is_file()
    finally:
        session.close()
        app.close()
        world.close()
