"""The Masks page in a real browser (Debian's Chromium through Playwright) at 1400 x 900, as a
person labels: the pair fills the canvas (each window at least 600 px wide, found in a screenshot),
a click on the wire in the left window fits the circle, accept, undo, accept again; then the
labeller is killed and started again, and the reloaded page carries on where the labels stop."""

import json
import os
import signal
import subprocess
import sys

import cv2
import numpy as np
import pytest

from houston.server.console.chromium import CHROMIUM_ARGS, chromium_path, wait_for_visible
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
VIEWPORT = {"width": 1400, "height": 900}
MIN_WINDOW_PX = 600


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


def window_boxes(screenshot: np.ndarray, rows: slice) -> list[tuple[int, int, int, int]]:
    """(x0, x1, y0, y1) screen px of each run of columns that are mostly not the page's white
    over `rows` (the windows drawn on the canvas), left to right, with the rows about the middle
    of `rows` that are drawn nearly across the run."""
    drawn = np.any(screenshot[rows].astype(int) < 245, axis=2)
    columns = np.flatnonzero(drawn.mean(axis=0) > 0.5)
    boxes: list[tuple[int, int, int, int]] = []
    for run in np.split(columns, np.flatnonzero(np.diff(columns) > 4) + 1) if len(columns) else []:
        if len(run) < 100:
            continue
        across = np.any(screenshot[:, run[0] : run[-1] + 1].astype(int) < 245, axis=2).mean(axis=1) > 0.9
        top = bottom = (rows.start + rows.stop) // 2
        while top > 0 and across[top - 1]:
            top -= 1
        while bottom < len(across) - 1 and across[bottom + 1]:
            bottom += 1
        boxes.append((int(run[0]), int(run[-1]) + 1, top, bottom + 1))
    return boxes


def test_the_pair_fills_the_canvas_a_click_fits_and_it_carries_on_after_a_kill(tmp_path):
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
            page.wait_for_timeout(3000)  # the windows' textures, the camera framed on the pair
            shot = cv2.imdecode(np.frombuffer(page.screenshot(), np.uint8), cv2.IMREAD_COLOR)
            cv2.imwrite(str(tmp_path / "page.png"), shot)
            boxes = window_boxes(shot, slice(300, 500))  # below the software-WebGL notice
            assert len(boxes) == 2, boxes
            (l0, l1, _, _), (r0, r1, top, bottom) = boxes  # rows: the right one's (no notice on it)
            assert l1 - l0 >= MIN_WINDOW_PX and r1 - r0 >= MIN_WINDOW_PX and l1 <= r0, boxes
            page.mouse.click((l0 + l1) / 2, (top + bottom) / 2)  # a click on the left window's middle
            wait_for_visible(page.get_by_text("1 click(s)"), PAGE_MS)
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
    first = json.loads((out / "labels.jsonl").read_text().splitlines()[0])
    (click,) = first["clicks"]  # where on the window the click fell: its middle pixel
    assert click["image"] == "left"
    assert click["u"] == pytest.approx(127.5, abs=2) and click["v"] == pytest.approx(95.5, abs=2)
