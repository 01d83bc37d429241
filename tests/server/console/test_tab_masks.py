"""The console's Masks tab, driven by a scripted websocket client: only the browser holding
control labels; accept and undo change what is stored; the images are the pair's windows."""

import numpy as np
import pytest

from houston.server.console.app import ConsoleApp
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.driver import ConsoleDriver
from houston.server.console.headless import HeadlessConsole
from houston.server.console.tab_masks import SHOWN_SCALE, overlay
from houston.server.datasets.mask_labels import DEFAULT_WIRE_DIAMETER_M, MaskLabels, MaskLabelSession
from houston.server.datasets.pair_estimates import make_estimator
from houston.server.datasets.snapshot import render_stereo_snapshots
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld
from tests.conftest import free_port


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    root = tmp_path_factory.mktemp("masks")
    world = SimWorld()
    render_stereo_snapshots(world, root / "pairs", 2, seed=3)
    masks = MaskLabelSession(root / "pairs", root / "labels", make_estimator(), DEFAULT_WIRE_DIAMETER_M)
    session = HeadlessConsole(sim_rig(world), ConsoleConfig(method="open_loop", demos=root / "demos"))
    app = ConsoleApp(session, port=free_port(), masks=masks)
    yield app
    session.close()
    app.close()
    world.close()


def test_only_the_browser_in_control_accepts_and_undoes(app):
    driver = ConsoleDriver(app.url)
    labels = MaskLabels(app.masks.store.root)
    try:
        driver.wait_for_text("0 accepted, 0 rejected of 2")
        driver.click("Decide", "Accept")  # read-only: nothing is stored
        driver.click("Take control")
        driver.wait_for_text("control: browser")
        assert labels.tally().accepted == 0
        driver.click("Decide", "Accept")
        driver.wait_for_text("1 accepted, 0 rejected of 2")
        assert labels.tally().accepted == 1
        driver.click("Decide", "Undo")
        driver.wait_for_text("0 accepted, 0 rejected of 2; pair pair_0000")
        assert labels.tally().accepted == 0
    finally:
        driver.close()


def test_the_windows_are_shown_enlarged_with_the_mask_over_them(app):
    rgb, mask = app.masks.pair.rgb_left, app.masks.masks()[0]
    shown = overlay(rgb, mask)
    assert shown.shape == (rgb.shape[0] * SHOWN_SCALE, rgb.shape[1] * SHOWN_SCALE, 3)
    v, u = np.argwhere(mask)[0]
    assert tuple(shown[v * SHOWN_SCALE, u * SHOWN_SCALE]) == (255, 40, 40)


def test_a_snapshot_from_the_console_joins_the_pairs_to_label(app):
    driver = ConsoleDriver(app.url)
    try:
        driver.wait_for_text("of 2")
        driver.click("Take control")
        driver.wait_for_text("control: browser")
        driver.click("Snapshot the stereo pair")
        driver.wait_for_text("of 3", timeout_s=60)
    finally:
        driver.close()
    folder = app.masks.folders[-1]
    assert folder.name == "pair_0002" and (folder / "gripper.json").is_file()
    assert "truth" not in (folder / "gripper.json").read_text()  # a camera's pair: no ground truth
