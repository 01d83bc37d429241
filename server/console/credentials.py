"""Who may open a HOUSTON page served off loopback, and as what: the operator's and the viewer's
secrets (`Credentials`), either fresh tokens printed as sign-in URLs or read from a password file.

A password file holds one secret per role, one line each; blank lines and `#` comments are left
out::

    operator: a-long-secret-of-12-or-more-characters
    viewer: another-one-for-people-who-only-watch

The `operator:` line is required, the `viewer:` line optional (without it nobody can sign in as a
viewer). A secret is MIN_SECRET_CHARS or more printable characters without spaces; the two differ.
The file must be readable by its owner only (`chmod 600`), as ssh asks of a private key: a
secret that other accounts can read is no secret. A file that breaks a rule is refused in one line
naming the file and the line (never the secret).
"""

from __future__ import annotations

import hmac
import secrets
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from houston.core.errors import HoustonError

__all__ = [
    "MIN_SECRET_CHARS",
    "ROLES",
    "TOKEN_BYTES",
    "CredentialError",
    "Credentials",
    "Role",
    "load_password_file",
]

Role = Literal["operator", "viewer"]
ROLES: tuple[Role, ...] = ("operator", "viewer")
# Shortest secret (characters) a password file may hold.
MIN_SECRET_CHARS = 12
# Random bytes in a generated token (printed URL-safe base64: 32 characters).
TOKEN_BYTES = 24


class CredentialError(HoustonError):
    """A credential cannot be used: a malformed or readable-by-others password file, a short secret."""


def _check_secret(role: Role, secret: str, where: str) -> None:
    if len(secret) < MIN_SECRET_CHARS:
        raise CredentialError(f"{where}: the {role} secret must be {MIN_SECRET_CHARS} or more characters")
    if not secret.isprintable() or any(c.isspace() for c in secret):
        raise CredentialError(f"{where}: the {role} secret must be printable characters without spaces")


@dataclass(frozen=True)
class Credentials:
    """The secret that signs in as operator (may act, take control) and, if any, the one that
    signs in as viewer (sees everything, presses nothing). `source`: where they came from, for
    messages ("generated" or the password file's path)."""

    operator: str
    viewer: str | None = None
    source: str = "generated"

    def __post_init__(self) -> None:
        _check_secret("operator", self.operator, self.source)
        if self.viewer is not None:
            _check_secret("viewer", self.viewer, self.source)
            if hmac.compare_digest(self.operator.encode(), self.viewer.encode()):
                raise CredentialError(f"{self.source}: the operator and viewer secrets must differ")

    @property
    def generated(self) -> bool:
        """Whether these are fresh tokens (printed as URLs) rather than a password file's."""
        return self.source == "generated"

    @classmethod
    def generate(cls) -> Credentials:
        """Fresh random tokens for both roles (`secrets.token_urlsafe`, TOKEN_BYTES each)."""
        return cls(secrets.token_urlsafe(TOKEN_BYTES), secrets.token_urlsafe(TOKEN_BYTES))

    def by_role(self) -> dict[Role, str]:
        """Each role that can sign in, with its secret."""
        found: dict[Role, str] = {"operator": self.operator}
        if self.viewer is not None:
            found["viewer"] = self.viewer
        return found

    def role_of(self, secret: str) -> Role | None:
        """The role `secret` signs in as, None for none. Constant time in the secret: every role's
        secret is compared in full (`hmac.compare_digest`), whichever matches."""
        given = secret.encode("utf-8", "surrogateescape")
        found: Role | None = None
        for role, known in self.by_role().items():
            if hmac.compare_digest(given, known.encode()):
                found = role
        return found


def load_password_file(path: Path) -> Credentials:
    """The credentials in password file `path` (format: this module's docstring); one
    CredentialError line naming the file and line for anything else."""
    where = f"password file {path}"
    try:
        mode = path.stat().st_mode
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CredentialError(f"{where} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise CredentialError(f"{where} cannot be read: {getattr(exc, 'strerror', None) or exc}") from None
    if not stat.S_ISREG(mode):
        raise CredentialError(f"{where} is not a file")
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise CredentialError(
            f"{where} is open to other accounts; make it the owner's only: chmod 600 {path}"
        )
    found: dict[str, str] = {}
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        name, colon, secret = stripped.partition(":")
        role = next((r for r in ROLES if r == name.strip()), None)
        if not colon or role is None:
            raise CredentialError(f"{where} line {number}: expected `operator: SECRET` or `viewer: SECRET`")
        if role in found:
            raise CredentialError(f"{where} line {number}: a second {role} line")
        _check_secret(role, secret.strip(), f"{where} line {number}")
        found[role] = secret.strip()
    if "operator" not in found:
        raise CredentialError(f"{where} has no `operator: SECRET` line")
    return Credentials(found["operator"], found.get("viewer"), source=str(path))
