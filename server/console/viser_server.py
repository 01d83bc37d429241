"""What every HOUSTON page served by viser shares: the server on the asked-for port (a taken one
is an error, never another), guarded against what no viser client sends (`ws_guard`), behind a
sign-in gate where it is served off loopback or given credentials (`serve_page`, `gate.py`), the
brand's theme without a share button, notifications to one browser, and running an action for a
browser with a failure told to it."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable

import viser

from houston.core.errors import HoustonError
from houston.server.console.access import Access, needs_gate
from houston.server.console.assets import ConsoleAssets
from houston.server.console.gate import UPSTREAM_HOST, SignInGate
from houston.server.console.ws_guard import install_ws_guard

__all__ = ["notify", "open_server", "run_telling", "serve_page"]


def open_server(
    assets: ConsoleAssets, host: str, port: int, label: str, quiet: bool = False
) -> viser.ViserServer:
    """A viser server on `host`:`port` (0: any free port) in the brand's theme, its websocket
    guarded (`install_ws_guard`: a bad message or a bare TCP connect is one line, no traceback).
    `quiet`: without viser's banner (behind a gate, its address is not the one to open)."""
    install_ws_guard()
    with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
        server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
    if port and server.get_port() != port:  # viser moves to the next free port by itself
        taken = server.get_port()
        server.stop()
        raise HoustonError(f"cannot serve on {host} port {port}: it is taken (viser offered {taken})")
    server.gui.configure_theme(
        titlebar_content=assets.titlebar(),
        control_width="large",
        dark_mode=assets.dark_mode,
        show_logo=False,
        show_share_button=False,
        brand_color=assets.brand_rgb,
    )
    return server


def serve_page(
    assets: ConsoleAssets, host: str, port: int, label: str, access: Access | None = None
) -> tuple[viser.ViserServer, SignInGate | None]:
    """The page's viser server and, where `access` has credentials, the sign-in gate in front of it:
    the gate on `host`:`port`, viser on UPSTREAM_HOST at a private free port. Without credentials
    viser itself on `host`:`port`, on loopback only (`access.needs_gate`: off loopback, an error)."""
    gated = needs_gate(host, access)
    if access is None or not gated:
        return open_server(assets, host, port, label), None
    server = open_server(assets, UPSTREAM_HOST, 0, label, quiet=True)
    try:
        gate = SignInGate(access, host, port, server.get_port(), assets.title, assets.primary_color)
    except BaseException:
        server.stop()
        raise
    return server, gate


def notify(server: viser.ViserServer, client_id: int | None, title: str, body: str) -> None:
    """A red notification to browser `client_id` (none: nobody)."""
    client = server.get_clients().get(client_id) if client_id is not None else None
    if client is not None:
        client.add_notification(title, body, auto_close_seconds=5.0, color="red")


def run_telling(action: Callable[[], object], tell: Callable[[str, str], None]) -> bool:
    """Run `action`; a HoustonError is told ("Not now", its line) instead. Whether it ran through."""
    try:
        action()
    except HoustonError as exc:
        tell("Not now", str(exc))
        return False
    return True
