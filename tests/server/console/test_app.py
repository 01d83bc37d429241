"""The console in the browser, driven by a scripted websocket client: control ownership,
buttons that enqueue actions, labelling with the arrows, status text, no share links."""

import pytest

from houston.server.console.app import ConsoleApp
from houston.server.console.console_config import ConsoleConfig
from houston.server.console.control_lock import ShareRefused
from houston.server.console.driver import ConsoleDriver
from houston.server.console.headless import HeadlessConsole
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld
from tests.conftest import free_port


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    world = SimWorld()
    session = HeadlessConsole(
        sim_rig(world),
        ConsoleConfig(method="open_loop", demos=tmp_path_factory.mktemp("demos")),
    )
    app = ConsoleApp(session, port=free_port())
    yield app
    session.close()
    app.close()
    world.close()


def test_a_browser_takes_control_resets_acquires_and_labels(app):
    a, b = ConsoleDriver(app.url), ConsoleDriver(app.url)
    try:
        a.wait_for_text("control: nobody")
        a.set("Configuration", 15)
        a.click("Reset")  # read-only: nothing happens
        a.click("Take control")
        a.wait_for_text("control: browser")
        a.click("Reset")
        a.wait_for_text("configuration 15")
        b.click("Acquire")  # the other browser only watches
        a.click("Acquire")
        a.wait_for_text("acquire: done", timeout_s=60)
        a.wait_for(lambda: not a.element("Grasp")["disabled"], "buttons enabled again")
        a.click("Move the receiver and label", "→")
        a.wait_for_text("PSM2 x: 1", timeout_s=30)
        assert app.session.dataset.entries()[-1]["label"] == 1
        b.click("Stop")  # anyone may stop
        b.wait_for_text("stop requested")
    finally:
        a.close()
        b.close()


def test_the_page_lists_every_control(app):
    client = ConsoleDriver(app.url)
    try:
        client.wait_for_text("control:")
        for label in (
            "Reset",
            "Acquire",
            "Present",
            "Position",
            "Grasp",
            "Full handover",
            "Run N handovers",
            "Run grid",
            "Stop",
            "Undo last label",
        ):
            client.wait_for(lambda label=label: client.has(label), f"the {label!r} button")
            assert client.element(label)["type"] == "GuiButtonMessage"
    finally:
        client.close()


def test_the_method_picker_offers_every_registered_method(app):
    from houston.control.methods import METHOD_NAMES

    client = ConsoleDriver(app.url)
    try:
        client.wait_for(lambda: client.has("Method"), "the method picker")
        picker = client.element("Method")
        assert picker["type"] == "GuiDropdownMessage"
        assert tuple(picker["options"]) == METHOD_NAMES
    finally:
        client.close()


def test_share_links_are_refused(app):
    with pytest.raises(ShareRefused):
        app.server.request_share_url()


@pytest.mark.slow
def test_a_recorded_trial_is_reviewed_from_the_browser(app, tmp_path):
    from houston.server.console.review import ReviewSession
    from houston.server.eval.evaluate import run_one
    from houston.server.eval.plan import TrialSpec
    from houston.server.recordings.results import ResultStore

    out = tmp_path / "eval-r"
    world = SimWorld()
    ResultStore(out).append(run_one(TrialSpec("single", "open_loop", 12, "PSM1", seed=12), world, out, "all"))
    world.close()
    app.review = ReviewSession(tmp_path)
    client = ConsoleDriver(app.url)
    try:
        client.click("Refresh runs")
        client.wait_for(lambda: "eval-r" in client.element("Run")["options"], "the run listed")
        client.set("Run", "eval-r")
        client.wait_for(lambda: client.element("Trial")["options"][0].startswith("single/"), "trials listed")
        client.set("Trial", client.element("Trial")["options"][0])
        client.click("Load")
        client.wait_for_text("handover(s)")
        client.wait_for_text("phase `")
        client.click("Back to live")
    finally:
        client.close()
