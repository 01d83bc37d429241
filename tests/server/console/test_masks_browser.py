"""The Masks page in a real browser (Debian's Chromium through Playwright), as a person labels:
the proposal shows, a move corrects it, accept, undo, accept again; then the labeller is killed
and started again, and the reloaded page carries on where the labels stop."""

import os
import signal
import subprocess
import sys

import pytest

from houston.server.console.chromium import CHROMIUM_ARGS, VIEWPORT, chromium_path, wait_for_visible
from houston.server.datasets.snapshot import render_stereo_snapshots
from houston.sim.world import SimWorld
from tests.conftest import free_port

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        chromium_path() is None, reason="Debian's chromium is not installed (.ci/run installs it)"
    ),
]

PAGE_MS = 60_000


def _labeller(pairs, out, port) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "houston.server.cli", "label", "masks", "--pairs", str(pairs)]
    cmd += ["--out", str(out), "--port", str(port)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    seen = []
    for line in proc.stdout:  # the page is served once this line is printed (viser's banner first)
        seen.append(line)
        if "mask labelling on" in line:
            return proc
    raise AssertionError("the labeller ended before serving: " + "".join(seen))


def test_propose_correct_accept_undo_and_carry_on_after_a_kill(tmp_path):
    from playwright.sync_api import sync_playwright

    world = SimWorld()  # full size: at half, too few row peaks for a circle
    render_stereo_snapshots(world, tmp_path / "pairs", 3, seed=7)
    world.close()
    out, port = tmp_path / "labels", free_port()
    proc = _labeller(tmp_path / "pairs", out, port)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium_path(), args=CHROMIUM_ARGS)
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(f"http://127.0.0.1:{port}")
            wait_for_visible(page.get_by_text("0 accepted, 0 rejected of 3"), PAGE_MS)
            wait_for_visible(page.get_by_text("proposed: the network's"), PAGE_MS)
            page.get_by_role("button", name="→").click()
            wait_for_visible(page.get_by_text("1 edit(s) on this pair"), PAGE_MS)
            page.get_by_role("button", name="Accept").click()
            wait_for_visible(page.get_by_text("1 accepted, 0 rejected of 3"), PAGE_MS)
            page.get_by_role("button", name="Undo").click()
            wait_for_visible(page.get_by_text("0 accepted, 0 rejected of 3; pair pair_0000"), PAGE_MS)
            page.get_by_role("button", name="Accept").click()
            wait_for_visible(page.get_by_text("1 accepted, 0 rejected of 3; pair pair_0001"), PAGE_MS)
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(10)
            proc = _labeller(tmp_path / "pairs", out, port)
            page.reload()
            wait_for_visible(page.get_by_text("1 accepted, 0 rejected of 3; pair pair_0001"), PAGE_MS)
            browser.close()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    assert (out / "in_gripper" / "manifest.jsonl").read_text().count("\n") == 1
