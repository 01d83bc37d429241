"""The sign-in options of `houston console` and `houston label masks`: off loopback fresh tokens
(or the password file's), on loopback none; a malformed password file or half a TLS pair is one
line before anything starts; the mask page off loopback prints its URLs and refuses without one."""

import os
import re
import signal
import subprocess
import sys

import pytest

from houston.server.bench.signin_client import exchange, page_head, status_of
from houston.server.cli import main
from houston.server.cli.options import SignIn

HOST = "127.0.0.2"


@pytest.fixture
def password_file(tmp_path):
    path = tmp_path / "passwords"
    path.write_text("operator: operator-secret-1\nviewer: viewer-secret-22\n")
    os.chmod(path, 0o600)
    return path


def test_off_loopback_tokens_are_generated_and_on_loopback_nothing_is_asked(password_file):
    assert SignIn().access("127.0.0.1") is None and SignIn().access("localhost") is None
    generated = SignIn().access(HOST)
    assert generated is not None and generated.credentials is not None and generated.credentials.generated
    from_file = SignIn(password_file=password_file).access("127.0.0.1")
    assert from_file is not None and from_file.credentials is not None
    assert from_file.credentials.role_of("viewer-secret-22") == "viewer"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--password-file", "{bad}"], "line 1: expected `operator: SECRET` or `viewer: SECRET`"),
        (["--password-file", "{open}"], "chmod 600"),
        (["--password-file", "/no/such/file"], "does not exist"),
        (["--tls-cert", "{bad}"], "--tls-cert and --tls-key go together"),
        (["--tls-cert", "{bad}", "--tls-key", "{bad}"], "cannot be loaded together"),
    ],
)
@pytest.mark.parametrize("command", [["console", "--host", HOST], ["label", "masks", "--pairs", "{tmp}"]])
def test_bad_sign_in_options_are_one_line_before_anything_starts(tmp_path, capsys, options, message, command):
    bad, wide_open = tmp_path / "bad", tmp_path / "open"
    bad.write_text("admin = hunter2-hunter2\n")
    os.chmod(bad, 0o600)
    wide_open.write_text("operator: operator-secret-1\n")
    os.chmod(wide_open, 0o644)
    names = {"bad": str(bad), "open": str(wide_open), "tmp": str(tmp_path)}
    args = [word.format(**names) for word in [*command, *options]]
    if command[0] == "label":
        args += ["--out", str(tmp_path / "labels")]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("houston: error: ") and message in err and len(err.splitlines()) == 1
    assert "hunter2" not in err


@pytest.mark.slow  # renders a stereo snapshot and starts the labeller: about 15 s
def test_the_mask_page_off_loopback_prints_two_urls_and_refuses_without_one(tmp_path):
    from houston.server.datasets.snapshot import render_stereo_snapshots
    from houston.sim.world import SimWorld

    world = SimWorld()
    render_stereo_snapshots(world, tmp_path / "pairs", 1, seed=3)
    world.close()
    cmd = [sys.executable, "-m", "houston.server.cli", "label", "masks", "--pairs", str(tmp_path / "pairs")]
    cmd += ["--out", str(tmp_path / "labels"), "--host", HOST, "--port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    try:
        lines = []
        for line in proc.stdout:
            lines.append(line)
            if line.startswith("viewer"):
                break
        urls = dict(re.findall(r"^(operator|viewer)[^:]*: (http://\S+)$", "".join(lines), re.MULTILINE))
        assert set(urls) == {"operator", "viewer"}, "".join(lines)
        port = int(urls["operator"].split(":")[2].split("/")[0])
        assert status_of(exchange(HOST, port, page_head(HOST, port, "/"))) == 401
        target = urls["viewer"].split(f":{port}", 1)[1]
        assert status_of(exchange(HOST, port, page_head(HOST, port, target))) == 303
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=20)
