"""Who may reach a HOUSTON page, as its server is told (`Access`): the credentials a sign-in gate
asks for (none: open, on loopback only), the lab's TLS certificate if any (`TlsFiles`) and the
limit on failed sign-ins. The rule: a page is never served off loopback (anything but LOOPBACK_HOSTS,
127.0.0.2 included) without credentials; `needs_gate` says when a gate stands in front of viser."""

from __future__ import annotations

import ssl
from dataclasses import dataclass, field
from pathlib import Path

from houston.core.errors import HoustonError
from houston.server.console.credentials import CredentialError, Credentials
from houston.server.console.signin_limit import SignInLimit

__all__ = ["LOOPBACK_HOSTS", "Access", "TlsFiles", "is_loopback_host", "needs_gate"]

# The addresses served as before, without sign-in: this machine's own loopback names. Every other
# address, other 127/8 addresses included (the tests' "other machine"), signs in.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


def is_loopback_host(host: str) -> bool:
    """Whether `host` is one of LOOPBACK_HOSTS (served without sign-in)."""
    return host in LOOPBACK_HOSTS


@dataclass(frozen=True)
class TlsFiles:
    """The lab's certificate (PEM, the chain after it if any) and its private key (PEM) to serve
    https with; both must exist and load together."""

    cert: Path
    key: Path

    def __post_init__(self) -> None:
        for name, path in (("cert", self.cert), ("key", self.key)):
            if not path.is_file():
                raise CredentialError(f"--tls-{name} {path} does not exist")
        self.context()  # a certificate and key that do not load (or do not match) fail now

    def context(self) -> ssl.SSLContext:
        """A server-side TLS context (TLS 1.2 or later) with the certificate and key loaded."""
        context = ssl.SSLContext(ssl.PROTOCOL_TLS_SERVER)
        context.minimum_version = ssl.TLSVersion.TLSv1_2
        try:
            context.load_cert_chain(self.cert, self.key)
        except (ssl.SSLError, OSError) as exc:
            reason = getattr(exc, "reason", None) or getattr(exc, "strerror", None) or exc
            raise CredentialError(
                f"--tls-cert {self.cert} / --tls-key {self.key}: cannot be loaded together ({reason})"
            ) from None
        return context


@dataclass(frozen=True)
class Access:
    """How a page's server admits browsers: `credentials` to sign in with (None: no sign-in, only
    allowed on loopback), `tls` to serve https with (None: http), `limit` on failed sign-ins."""

    credentials: Credentials | None = None
    tls: TlsFiles | None = None
    limit: SignInLimit = field(default_factory=SignInLimit)

    def __post_init__(self) -> None:
        if self.tls is not None and self.credentials is None:
            raise HoustonError("TLS is served by the sign-in gate: give it credentials too")


def needs_gate(host: str, access: Access | None) -> bool:
    """Whether a page on `host` is served behind a sign-in gate: where `access` has credentials.
    Off loopback without them: a HoustonError (never an open port off loopback)."""
    gated = access is not None and access.credentials is not None
    if not gated and not is_loopback_host(host):
        raise HoustonError(
            f"refusing to serve on {host} without sign-in: off loopback ({', '.join(LOOPBACK_HOSTS)}) every"
            " browser must sign in (give credentials: generated tokens or a password file)"
        )
    return gated
