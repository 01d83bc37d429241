"""The sign-in secrets: generated tokens, the password file's format and its one-line refusals,
and the constant-time role lookup."""

import os
from pathlib import Path

import pytest

from houston.server.console.credentials import CredentialError, Credentials, load_password_file

OPERATOR = "operator-secret-1"
VIEWER = "viewer-secret-22"


def _file(tmp_path: Path, text: str, mode: int = 0o600) -> Path:
    path = tmp_path / "passwords"
    path.write_text(text)
    os.chmod(path, mode)
    return path


def test_generated_tokens_differ_and_sign_in_as_their_role():
    a, b = Credentials.generate(), Credentials.generate()
    assert a.generated and a.operator != b.operator and a.viewer is not None
    assert a.role_of(a.operator) == "operator"
    assert a.role_of(a.viewer) == "viewer"
    assert a.role_of(b.operator) is None
    assert a.role_of("") is None
    assert a.role_of(a.operator[:-1]) is None


def test_a_password_file_with_comments_and_both_roles(tmp_path):
    path = _file(tmp_path, f"# the bench PC\n\noperator: {OPERATOR}\nviewer:{VIEWER}  \n")
    credentials = load_password_file(path)
    assert credentials.by_role() == {"operator": OPERATOR, "viewer": VIEWER}
    assert not credentials.generated
    assert credentials.role_of(VIEWER) == "viewer"


def test_the_viewer_line_is_optional(tmp_path):
    credentials = load_password_file(_file(tmp_path, f"operator: {OPERATOR}\n"))
    assert credentials.viewer is None and credentials.role_of(VIEWER) is None


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (f"admin: {OPERATOR}\n", "line 1: expected `operator: SECRET` or `viewer: SECRET`"),
        (f"operator {OPERATOR}\n", "line 1: expected `operator: SECRET`"),
        (f"operator: {OPERATOR}\noperator: {VIEWER}\n", "line 2: a second operator line"),
        ("operator: short\n", "line 1: the operator secret must be 12 or more characters"),
        ("operator: has a space in it\n", "without spaces"),
        (f"viewer: {VIEWER}\n", "has no `operator: SECRET` line"),
        (f"operator: {OPERATOR}\nviewer: {OPERATOR}\n", "the operator and viewer secrets must differ"),
        ("", "has no `operator: SECRET` line"),
    ],
)
def test_a_malformed_password_file_is_one_line_naming_it_never_the_secret(tmp_path, text, message):
    with pytest.raises(CredentialError) as error:
        load_password_file(_file(tmp_path, text))
    line = str(error.value)
    assert message in line and "passwords" in line and "\n" not in line
    assert OPERATOR not in line and VIEWER not in line


def test_a_password_file_others_can_read_or_none_at_all_is_refused(tmp_path):
    with pytest.raises(CredentialError, match="chmod 600"):
        load_password_file(_file(tmp_path, f"operator: {OPERATOR}\n", mode=0o644))
    with pytest.raises(CredentialError, match="does not exist"):
        load_password_file(tmp_path / "nosuch")
