"""Every `houston` command the README prints parses as printed: its command words name a
command and its options are that command's, with values of the right kind. A command whose
input files a reader makes first (their own snapshots, labels, demonstrations) may stop at the
check that they exist, and only there."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from houston.core.errors import HoustonError
from houston.server.cli import parse

ROOT = Path(__file__).resolve().parents[1]
FENCE = re.compile(r"^```[^\n]*\n(?P<body>.*?)^```", re.M | re.S)
INLINE = re.compile(r"`(?P<command>houston [^`]+)`")
# What a command may say of a printed path that a reader makes before running it.
MISSING_INPUT = re.compile(r"does not exist")


def readme_commands(text: str) -> list[str]:
    """Every `houston ...` command of `text`: each line of a fenced block that starts with one
    (after a `&&`, too), and each inline code span that is one."""
    found: list[str] = []
    for block in FENCE.finditer(text):
        for line in block["body"].splitlines():
            found += [part.strip() for part in line.split("&&") if part.strip().startswith("houston ")]
    outside = FENCE.sub("", text)
    found += [m["command"].strip() for m in INLINE.finditer(outside)]
    return found


def test_the_extractor_finds_block_lines_chained_commands_and_inline_spans() -> None:
    text = "run `houston demo --config 3`\n\n```\npip install -e . && houston console\nls\n```\n"
    assert readme_commands(text) == ["houston console", "houston demo --config 3"]


COMMANDS = readme_commands((ROOT / "README.md").read_text())


def test_the_readme_prints_commands() -> None:
    assert len(COMMANDS) >= 15


@pytest.mark.parametrize("command", COMMANDS)
def test_each_readme_command_parses_as_printed(command: str, monkeypatch) -> None:
    monkeypatch.chdir(ROOT)  # as a reader runs them: from the clone (control/weights/ and so on)
    argv = shlex.split(command)[1:]
    try:
        parse(argv)
    except SystemExit as exc:  # a usage error: tyro's, one line on stderr
        pytest.fail(f"{command!r} does not parse (exit {exc.code})")
    except HoustonError as exc:
        assert MISSING_INPUT.search(str(exc)), f"{command!r}: {exc}"
