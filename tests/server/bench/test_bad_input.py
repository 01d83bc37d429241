"""The fault suite's bad-input case: a row for every command, and every row refused as it
expects (the case itself is slow: about 45 `houston` start-ups)."""

import string
from dataclasses import fields

import pytest

from houston.server.bench.faults.bad_input import BadFiles, bad_input_case, check
from houston.server.bench.faults.bad_input_cases import BAD_INPUTS, REFUSED, WARNED, BadInput
from houston.server.cli import COMMANDS, Group

# Seconds the whole case may take on a busy two-core machine (about 3 minutes on an idle one).
CASE_TIMEOUT_S = 900


def _commands() -> set[tuple[str, ...]]:
    """Every command of the CLI as its words, groups expanded (`bench sim`, `train grasp`)."""
    words: set[tuple[str, ...]] = set()
    for name, target in COMMANDS.items():
        if isinstance(target, Group):
            words |= {(name, sub) for sub in target.commands}
        else:
            words.add((name,))
    return words


FILES = BadFiles(**{f.name: f"<{f.name}>" for f in fields(BadFiles) if f.name != "port"}, port=1)


def test_every_command_has_a_bad_input_row():
    assert _commands() - {row.command for row in BAD_INPUTS} == set()
    assert {row.command for row in BAD_INPUTS} <= _commands()


def test_rows_have_unique_names_and_only_known_placeholders():
    names = [row.name for row in BAD_INPUTS]
    assert len(names) == len(set(names))
    known = {f.name for f in fields(BadFiles)}
    for row in BAD_INPUTS:
        for text in (*row.args, row.expect):
            assert {name for _, name, _, _ in string.Formatter().parse(text) if name} <= known, row


def test_the_check_wants_the_status_the_named_problem_last_and_no_traceback():
    row = BadInput(("urdf",), "no permission", "--out", ("--out", "{blocked}"), "{blocked}")
    assert check(row, FILES, REFUSED, "", "houston: error: --out <blocked>: cannot write\n\n")
    assert not check(row, FILES, 1, "", "houston: error: --out <blocked>: cannot write\n")
    assert not check(row, FILES, REFUSED, "", "houston: error: --out <blocked>\nsomething else\n")
    assert not check(row, FILES, REFUSED, "Traceback (most recent call last):", "--out <blocked>\n")
    assert not check(row, FILES, None, "", "")


def test_a_warning_row_wants_status_0_and_the_warning_on_any_line():
    row = BadInput(("eval",), "damaged JSONL", "report", (), "skipped 3", WARNED)
    assert check(row, FILES, WARNED, "report: x", "WARNING ...: skipped 3 damaged line(s)\nlater\n")
    assert not check(row, FILES, REFUSED, "", "WARNING ...: skipped 3 damaged line(s)\n")


@pytest.mark.slow
@pytest.mark.timeout(CASE_TIMEOUT_S)
def test_every_command_refuses_bad_input_with_one_line_and_no_traceback():
    result = bad_input_case()
    assert result.passed, result.figures["failing"]
    assert result.figures["tracebacks"] == "0"
    assert result.figures["commands"] == str(len(_commands()))
    refused = sum(row.status == REFUSED for row in BAD_INPUTS)
    assert result.figures["exit 2 with one line"] == str(refused)
