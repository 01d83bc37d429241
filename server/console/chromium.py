"""Chromium on a console page, for the benches and the browser tests (Playwright driving Debian's
Chromium; WebGL in software, as on a machine without a GPU)."""

from __future__ import annotations

import shutil
import time
from typing import Any

__all__ = [
    "CHROMIUM_ARGS",
    "PAGE_TIMEOUT_MS",
    "POLL_MS",
    "VIEWPORT",
    "chromium_path",
    "open_console_page",
    "wait_for_visible",
]

CHROMIUM_ARGS = ("--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader")
VIEWPORT = {"width": 1280, "height": 800}
# How long (ms) a fresh page may take to show the console's status.
PAGE_TIMEOUT_MS = 60_000
# How often (ms) `wait_for_visible` looks again.
POLL_MS = 200


def chromium_path() -> str | None:
    """Debian's Chromium, if installed."""
    return shutil.which("chromium")


def open_console_page(playwright: Any, url: str, viewport: dict[str, int] | None = None) -> tuple[Any, Any]:
    """(browser, page): Chromium showing the console at `url`, once its status has arrived."""
    browser = playwright.chromium.launch(
        executable_path=chromium_path() or "/usr/bin/chromium", args=CHROMIUM_ARGS
    )
    page = browser.new_page(viewport=viewport or VIEWPORT)
    page.goto(url)
    wait_for_visible(page.get_by_text("control: nobody"), PAGE_TIMEOUT_MS)
    return browser, page


def wait_for_visible(locator: Any, timeout_ms: float) -> None:
    """Wait until `locator` (a Playwright locator) matches a visible element; TimeoutError
    naming it after `timeout_ms`. It looks from here every POLL_MS: Playwright's own in-page
    wait (`locator.wait_for`) can miss an element viser's markdown shows, with Chromium drawing
    the 3D view in software on a busy machine."""
    page = locator.page
    deadline = time.monotonic() + timeout_ms / 1000
    while not (locator.count() and locator.first.is_visible()):
        if time.monotonic() > deadline:
            raise TimeoutError(f"no visible {locator} after {timeout_ms / 1000:.0f} s")
        page.wait_for_timeout(POLL_MS)
