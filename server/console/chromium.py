"""Chromium on a console page, for the benches and the browser tests (Playwright driving Debian's
Chromium; WebGL in software, as on a machine without a GPU)."""

from __future__ import annotations

import shutil
from typing import Any

CHROMIUM_ARGS = ("--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader")
VIEWPORT = {"width": 1280, "height": 800}
# How long (ms) a fresh page may take to show the console's status.
PAGE_TIMEOUT_MS = 60_000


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
    page.get_by_text("control: nobody").wait_for(timeout=PAGE_TIMEOUT_MS)
    return browser, page
