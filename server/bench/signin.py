"""`houston bench signin`: a page served off loopback (on 127.0.0.2, standing in for another
machine) behind its sign-in gate, tried `tries` times in every way in without a credential, and
what was served counted; then a viewer's presses, and what they changed.

Each try is a fresh connection: HTTP GETs of the page, of viser's page file and of a random path;
a wrong token, a wrong cookie, a wrong password to the sign-in form; a websocket upgrade without
a credential and with a wrong token; a websocket frame (a press of a button) sent as the first
bytes of a connection, and one sent right behind an upgrade without a credential. A try counts as
served if it got a 200 or 101 or any byte of viser's, if the gate piped it to viser, or if the
button's callback ran. The wrong credentials come from rotating source addresses
(127.0.1.x, under the failure limit each), so every one is checked against the secrets; one
address then fails the limit and tries the right token, which must be refused (429). Targets
(issue 44): 0 served without the credential in every kind; 0 presses by a viewer taking effect.
"""

from __future__ import annotations

import logging
import secrets
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from houston.core.errors import HoustonError
from houston.server.bench.signin_client import (
    client_frame,
    exchange,
    form_head,
    page_head,
    press_message,
    served,
    status_of,
    upgrade_head,
)
from houston.server.bench.target import Target
from houston.server.console.access import Access, is_loopback_host
from houston.server.console.assets import load_assets
from houston.server.console.credentials import Credentials
from houston.server.console.driver import ConsoleDriver
from houston.server.console.gate import SIGN_IN_PATH, TOKEN_PARAM, SignInGate
from houston.server.console.viser_server import serve_page

__all__ = ["BENCH_HOST", "KindResult", "SignInBenchResult", "bench_signin"]

# The "other machine": a loopback address other than 127.0.0.1 (Linux routes all of 127/8 to lo).
BENCH_HOST = "127.0.0.2"
# Seconds the bench waits after a kind for a press that got through to run its callback.
SETTLE_S = 0.5


@dataclass(frozen=True)
class KindResult:
    """One way in: `tries` made, `served` of them, the answers' statuses (None: no HTTP answer)."""

    name: str
    tries: int
    served: int
    statuses: dict[int | None, int]
    seconds: float

    def line(self) -> str:
        answers = ", ".join(
            f"{'closed' if s is None else s} x{n}" for s, n in sorted(self.statuses.items(), key=str)
        )
        return f"| {self.name} | {self.tries} | {self.served} | {answers} | {self.tries / self.seconds:.0f} |"


@dataclass
class SignInBenchResult:
    """The kinds tried, the presses that took effect, and the rest the targets need."""

    kinds: list[KindResult] = field(default_factory=list)
    presses_without: int = 0  # button callbacks run by the tries without a credential
    piped_without: int = 0  # connections the gate piped to viser for them
    viewer_presses: int = 0  # presses a viewer sent
    viewer_effects: int = 0  # of those, callbacks run
    operator_effects: int = 0  # the operator's one press, run (1: the count sees a press)
    failed_logged: tuple[int, int] = (0, 0)  # (failed sign-ins, lines logged)
    lockout_status: int | None = None  # the right token after the limit's failures

    def lines(self) -> list[str]:
        most = max(k.served for k in self.kinds) if self.kinds else 0
        failed, logged = self.failed_logged
        rows = [
            "| try, without the credential | tries | served | answers | tries/s |",
            "|---|---|---|---|---|",
            *(k.line() for k in self.kinds),
            f"piped to viser without a credential: {self.piped_without}; button presses taken:"
            f" {self.presses_without}; failed sign-ins logged: {logged} of {failed}; the right token"
            f" after the limit's failures: {self.lockout_status}",
            f"viewer: {self.viewer_presses} presses sent, {self.viewer_effects} taken;"
            f" operator: 1 press sent, {self.operator_effects} taken",
        ]
        targets = [
            Target(
                "0 requests served without the credential, every kind",
                f"{most + self.piped_without + self.presses_without} in the worst kind",
                most == 0 and self.piped_without == 0 and self.presses_without == 0,
            ),
            Target(
                "a viewer's presses change nothing",
                f"{self.viewer_effects} of {self.viewer_presses}",
                self.viewer_effects == 0 and self.operator_effects == 1,
            ),
            Target(
                "failed sign-ins logged and rate-limited",
                f"{self.failed_logged[1]} of {self.failed_logged[0]} logged, then {self.lockout_status}",
                self.failed_logged[0] == self.failed_logged[1] and self.lockout_status == 429,
            ),
        ]
        return rows + [t.line() for t in targets]


class _Tally(logging.Handler):
    """Counts the gate's log records (and keeps them off the screen while the bench runs)."""

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def emit(self, record: logging.LogRecord) -> None:
        self.count += 1


def _kind(name: str, tries: int, attempt: Callable[[int], bytes]) -> KindResult:
    statuses: Counter[int | None] = Counter()
    count = 0
    start = time.perf_counter()
    for i in range(tries):
        answer = attempt(i)
        statuses[status_of(answer)] += 1
        count += served(answer)
    return KindResult(name, tries, count, dict(statuses), time.perf_counter() - start)


def _source(i: int, per_address: int) -> str:
    """The i-th try's source address: 127.0.1.x, `per_address` tries each (then the next)."""
    n = i // per_address
    return f"127.0.{1 + n // 250}.{1 + n % 250}"


def bench_signin(tries: int, host: str = BENCH_HOST) -> SignInBenchResult:
    """Run every kind `tries` times against a gate on `host` (not a loopback name) at a free port."""
    if tries < 1:
        raise HoustonError(f"--tries must be >= 1, got {tries}")
    if is_loopback_host(host):
        raise HoustonError(f"--host must be off loopback (the other machine), got {host}")
    credentials = Credentials.generate()
    server, gate = serve_page(load_assets(), host, 0, "sign-in bench", Access(credentials))
    assert gate is not None
    presses: list[int | None] = []
    button = server.gui.add_button("Press")
    button.on_click(lambda e: presses.append(e.client_id))
    tally = _Tally()
    gate_log = logging.getLogger("houston.server.console.gate")
    gate_log.addHandler(tally)
    gate_log.propagate = False
    try:
        return _run(gate, credentials, presses, tally, tries)
    finally:
        gate_log.removeHandler(tally)
        gate_log.propagate = True
        gate.close()
        server.stop()


def _run(
    gate: SignInGate, credentials: Credentials, presses: list[int | None], tally: _Tally, tries: int
) -> SignInBenchResult:
    result = SignInBenchResult()
    uuid = _operator_press(gate, credentials, presses, result)
    host, port = gate.host, gate.port
    piped_before, presses_before = sum(gate.counts.admitted.values()), len(presses)
    per_address = gate.access.limit.failures - 1  # under the limit: every try reaches the check
    press = client_frame(press_message(uuid))
    kinds: dict[str, Callable[[int], bytes]] = {
        "GET /": lambda i: exchange(host, port, page_head(host, port, "/")),
        "GET /index.html (viser's page)": lambda i: exchange(
            host, port, page_head(host, port, "/index.html")
        ),
        "GET a random path": lambda i: exchange(
            host, port, page_head(host, port, f"/{secrets.token_hex(8)}")
        ),
        "GET / with a wrong token": lambda i: exchange(
            host,
            port,
            page_head(host, port, f"/?{TOKEN_PARAM}={secrets.token_urlsafe(24)}"),
            _source(i, per_address),
        ),
        "GET / with a wrong cookie": lambda i: exchange(
            host,
            port,
            page_head(host, port, "/", (f"Cookie: {gate.cookie_name}={secrets.token_urlsafe(32)}",)),
            _source(i + tries, per_address),
        ),
        "sign-in form, a wrong password": lambda i: exchange(
            host,
            port,
            form_head(host, port, SIGN_IN_PATH, secrets.token_urlsafe(16)),
            _source(i + 2 * tries, per_address),
        ),
        "websocket upgrade": lambda i: exchange(host, port, upgrade_head(host, port)),
        "websocket upgrade, a wrong token": lambda i: exchange(
            host,
            port,
            upgrade_head(host, port, f"/?{TOKEN_PARAM}={secrets.token_urlsafe(24)}"),
            _source(i + 3 * tries, per_address),
        ),
        "a press before any request": lambda i: exchange(host, port, press),
        "a press right behind an upgrade": lambda i: exchange(host, port, upgrade_head(host, port) + press),
    }
    for name, attempt in kinds.items():
        result.kinds.append(_kind(name, tries, attempt))
    time.sleep(SETTLE_S)
    result.presses_without = len(presses) - presses_before
    result.piped_without = sum(gate.counts.admitted.values()) - piped_before
    result.failed_logged = (gate.counts.failed, tally.count)
    lockout = "127.0.0.9"
    for _ in range(gate.access.limit.failures):
        exchange(host, port, page_head(host, port, f"/?{TOKEN_PARAM}=wrong-{secrets.token_hex(8)}"), lockout)
    right = page_head(host, port, f"/?{TOKEN_PARAM}={credentials.operator}")
    result.lockout_status = status_of(exchange(host, port, right, lockout))
    _viewer_presses(gate, credentials, presses, tries, result)
    return result


def _operator_press(
    gate: SignInGate, credentials: Credentials, presses: list[int | None], result: SignInBenchResult
) -> str:
    """The operator signs in with the token and presses the button once; the button's uuid."""
    operator = ConsoleDriver(f"{gate.url}/?{TOKEN_PARAM}={credentials.operator}")
    try:
        operator.click("Press")  # once the page has the button
        operator.wait_for(lambda: len(presses) > 0, "the operator's press", 10.0)
        result.operator_effects = len(presses)
        return str(operator.element("Press")["uuid"])
    finally:
        operator.close()


def _viewer_presses(
    gate: SignInGate,
    credentials: Credentials,
    presses: list[int | None],
    tries: int,
    result: SignInBenchResult,
) -> None:
    """A viewer presses the button `tries` times."""
    assert credentials.viewer is not None
    before = len(presses)
    viewer = ConsoleDriver(f"{gate.url}/?{TOKEN_PARAM}={credentials.viewer}")
    try:
        viewer.wait_for(lambda: viewer.has("Press"), "the button", 30.0)
        for _ in range(tries):
            viewer.click("Press")
        result.viewer_presses = tries
        time.sleep(SETTLE_S)
        result.viewer_effects = len(presses) - before
    finally:
        viewer.close()
