"""The console's Help tab: the help text from web_assets/ and, folded, the latest evaluation
report under the review root (Reload report reads it again)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import viser

from houston.server.console.assets import report_page

__all__ = ["HelpTab"]


class HelpTab:
    """The Help tab's text and report; `runs_root` gives the review root when the report is read."""

    def __init__(self, gui: viser.GuiApi, help_md: str, runs_root: Callable[[], Path]) -> None:
        self._runs_root = runs_root
        self.help_md = gui.add_markdown(help_md)
        with gui.add_folder("Evaluation report", expand_by_default=False):
            root = runs_root()
            # report_page inlines every image; an image_root only keeps viser from warning
            self.report_md = gui.add_markdown(report_page(root), image_root=root)
            reload = gui.add_button("Reload report")
            reload.on_click(lambda e: self.reload_report())

    def reload_report(self) -> None:
        self.report_md.content = report_page(self._runs_root())
