"""`houston label masks` in the browser: a viser page holding only the Masks tab, for labelling a
folder of snapshots away from any robot. On loopback no sign-in; elsewhere (or given credentials)
behind the sign-in gate as the console is (`viser_server.serve_page`); no share link; a taken port
is an error."""

from __future__ import annotations

import time
from collections.abc import Callable

from houston.server.console.access import Access
from houston.server.console.actions import Actions
from houston.server.console.assets import load_assets
from houston.server.console.tab_masks import MasksTab
from houston.server.console.viser_server import notify, run_telling, serve_page
from houston.server.datasets.mask_labels import MaskLabelSession

__all__ = ["PANEL_HEIGHT_PX", "PANEL_WIDTH_PX", "MaskLabelApp", "serve_mask_labels"]

# The controls' floating panel (CSS px), in the canvas's bottom-right corner below the pair.
PANEL_WIDTH_PX, PANEL_HEIGHT_PX = 560, 300


class MaskLabelApp:
    """The labelling page: a viser server with the Masks tab bound to `session`."""

    def __init__(
        self,
        session: MaskLabelSession,
        host: str = "127.0.0.1",
        port: int = 8090,
        access: Access | None = None,
    ) -> None:
        assets = load_assets()
        self.server, self.gate = serve_page(assets, host, port, f"{assets.title}: masks", access)
        self.host = host
        # The pair fills the canvas (side by side across its width); the controls float below it.
        self.tab = MasksTab(
            self.server.gui, session, Actions(act=self._act, tell=self._tell), scene=self.server.scene
        )
        self.server.gui.main_panel.float(x=-12, y=-12, width=PANEL_WIDTH_PX, height=PANEL_HEIGHT_PX)
        self.server.on_client_connect(self.tab.frame)

    @property
    def url(self) -> str:
        return self.gate.url if self.gate is not None else f"http://{self.host}:{self.server.get_port()}"

    def _tell(self, client_id: int | None, title: str, body: str) -> None:
        notify(self.server, client_id, title, body)

    def _act(self, client_id: int | None, action: Callable[[], object]) -> bool:
        return run_telling(action, lambda title, body: self._tell(client_id, title, body))

    def close(self) -> None:
        if self.gate is not None:
            self.gate.close()
        self.server.stop()


def serve_mask_labels(session: MaskLabelSession, host: str, port: int, access: Access | None = None) -> None:
    """Serve the labelling page until Ctrl-C (the CLI turns that into one line and 130)."""
    app = MaskLabelApp(session, host, port, access)
    print(
        f"HOUSTON mask labelling on {app.url} (Ctrl-C to stop); labels go to {session.store.root}", flush=True
    )
    for line in app.gate.sign_in_lines() if app.gate is not None else ():
        print(line, flush=True)
    try:
        while True:
            time.sleep(1.0)
    finally:
        app.close()
