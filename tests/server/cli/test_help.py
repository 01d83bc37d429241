"""`houston ... --help`: real subcommands, each with only its own options, and every option
with a help line of its own (not tyro's bare `(default: ...)`)."""

import dataclasses
import os
import re
import subprocess
import sys
import typing

import pytest
import tyro

from houston.server.cli import CLOSED_PIPE_STATUS, COMMANDS, Group, main

BOX_TITLES = ("options", "positional arguments")
SUPPRESS = typing.get_args(tyro.conf.Suppress[int])[1]  # the marker tyro.conf.Suppress adds


def _help(capsys, monkeypatch, *words: str) -> str:
    monkeypatch.setenv("COLUMNS", "200")  # few wrapped lines
    with pytest.raises(SystemExit) as exit_info:
        main([*words, "--help"])
    assert exit_info.value.code == 0
    return capsys.readouterr().out


def _sections(text: str) -> dict[str, list[str]]:
    """Title -> body lines of each section of a tyro help page: boxed (`╭─ options ─`) on a
    UTF-8 stdout, a title over a rule of dashes otherwise (as under pytest's capture)."""
    sections: dict[str, list[str]] = {}
    body: list[str] | None = None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if boxed := re.match(r"╭─ (.+?) ─", line):
            body = sections.setdefault(boxed[1], [])
        elif re.fullmatch(r" ?-{3,} *", line) and i > 0:
            if body and body[-1] == lines[i - 1].rstrip():
                body.pop()  # the title line, read as the previous section's last
            body = sections.setdefault(lines[i - 1].strip(), [])
        elif line.startswith("╰"):
            body = None
        elif body is not None:
            body.append(line.removeprefix("│").rstrip().removesuffix("│").rstrip())
    return sections


def _options(command: type) -> list[str]:
    """The options a command's dataclass offers: its fields, a nested config's fields in its
    place, fields marked `tyro.conf.Suppress` left out."""
    names: list[str] = []
    hints = typing.get_type_hints(command, include_extras=True)
    for f in dataclasses.fields(command):
        hint = hints[f.name]
        extras = typing.get_args(hint)[1:] if typing.get_origin(hint) is typing.Annotated else ()
        if any(
            extra is tyro.conf.Suppress or extra == typing.get_args(tyro.conf.Suppress[int])[1]
            for extra in extras
        ):
            continue
        inner = typing.get_args(hint)[0] if extras else hint
        names += _options(inner) if dataclasses.is_dataclass(inner) else [f.name]
    return names


def _entries(text: str) -> dict[str, str]:
    """Argument -> its help text (defaults and `(required)` left out), from the sections of
    options and positional arguments of a tyro help page."""
    entries: dict[str, str] = {}
    for title, body in _sections(text).items():
        if title not in BOX_TITLES:
            continue
        lines = [line for line in body if line.strip()]
        indent = min((len(line) - len(line.lstrip()) for line in lines), default=0)
        spec = None
        for line in lines:
            if len(line) - len(line.lstrip()) == indent:  # a new argument: `--name TYPE  help`
                spec, _, first = line.strip().partition("  ")
                entries[spec] = first.strip()
            elif spec is not None:
                entries[spec] = f"{entries[spec]} {line.strip()}".strip()
    return {spec: re.sub(r"\s*\((default|required|fixed)\b[^)]*\)$", "", h) for spec, h in entries.items()}


def _pages() -> list[tuple[tuple[str, ...], object]]:
    pages: list[tuple[tuple[str, ...], object]] = []
    for name, target in COMMANDS.items():
        pages.append(((name,), target))
        if isinstance(target, Group):
            pages += [((name, sub), fn) for sub, fn in target.commands.items()]
    return pages


BARE = {
    "-h, --help": "show this help message and exit",
    "--repeats INT": "",
    "--only [STR [STR ...]]": "ensembles, e.g. PSM1_x",
    "--out PATH": "",
    "{sim,bus}": "what to run",
}


@pytest.mark.parametrize(
    "page",
    [
        "usage: x\n\n"
        "╭─ positional arguments ─╮\n"
        "│ {sim,bus}       what to run (required) │\n"
        "╰────────────────────────╯\n"
        "╭─ options ─────────────╮\n"
        "│ -h, --help      show this help message and exit │\n"
        "│ --repeats INT   (default: 3) │\n"
        "│ --only [STR [STR ...]] │\n"
        "│                 ensembles, e.g. PSM1_x (default: ) │\n"
        "│ --out PATH      (required) │\n"
        "╰───────────────────────╯\n",
        "usage: x\n\nSome text.\n\n"
        " positional arguments   \n"
        " ---------------------- \n"
        "  {sim,bus}       what to run (required)\n"
        "                        \n"
        " options                \n"
        " ---------------------- \n"
        "  -h, --help      show this help message and exit \n"
        "  --repeats INT   (default: 3) \n"
        "  --only [STR [STR ...]] \n"
        "                  ensembles, e.g. PSM1_x (default: ) \n"
        "  --out PATH      (required) \n"
        "                        \n"
        " subcommands            \n"
        " ---------------------- \n"
        "  • a    does a\n",
    ],
    ids=["utf8", "ascii"],
)
def test_the_entries_parser_sees_bare_defaults(page):
    assert _entries(page) == BARE


def test_top_level_help_lists_every_command(capsys, monkeypatch):
    text = _help(capsys, monkeypatch)
    for name in COMMANDS:
        assert f"• {name} " in text


@pytest.mark.parametrize(
    ("words", "target"), _pages(), ids=lambda v: " ".join(v) if isinstance(v, tuple) else ""
)
def test_every_option_has_its_own_help(capsys, monkeypatch, words, target):
    text = _help(capsys, monkeypatch, *words)
    entries = _entries(text)
    assert entries.pop("-h, --help") == "show this help message and exit"
    if isinstance(target, Group):
        assert entries == {}
        for sub in target.commands:
            assert f"• {sub} " in text
        return
    assert len(entries) == len(_options(target)), entries
    bare = [spec for spec, help_text in entries.items() if not help_text]
    assert not bare, f"houston {' '.join(words)}: no help for {bare}"


@pytest.mark.parametrize(
    ("words", "own", "others"),
    [
        (
            ("bench", "sim"),
            ["--repeats", "--camera-scale", "--bench-file"],
            ["--scenes", "--endpoint", "--weights"],
        ),
        (("bench", "bus"), ["--endpoint", "--duration-s"], ["--repeats", "--scenes", "--bench-file"]),
        (("bench", "perception"), ["--scenes", "--weights", "--seed"], ["--repeats", "--camera-scale"]),
        (
            ("train", "segmentation"),
            ["--pretrain-epochs", "--no-sim", "--threads", "--crop-px"],
            ["--only", "--grasp-epochs"],
        ),
        (("train", "grasp"), ["--only", "--threads", "--grasp-epochs"], ["--pretrain-epochs", "--no-sim"]),
    ],
)
def test_subcommands_list_only_their_own_options(capsys, monkeypatch, words, own, others):
    text = _help(capsys, monkeypatch, *words)
    for option in own:
        assert option in text
    for option in others:
        assert option not in text


@pytest.mark.parametrize(
    "args",
    [
        ["bench", "sim", "--scenes", "5"],
        ["bench", "bus", "--repeats", "1"],
        ["train", "segmentation", "--data", "d", "--out", "o", "--only", "PSM1_x"],
        ["train", "grasp", "--data", "d", "--out", "o", "--no-sim"],
        ["bench"],
        ["train", "--data", "d", "--out", "o"],
    ],
)
def test_another_subcommands_option_is_refused(capsys, args):
    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    capsys.readouterr()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["bench", "perception", "--scenes", "0"], "--scenes must be >= 1, got 0"),
        (["bench", "sim", "--repeats", "0"], "--repeats must be >= 1, got 0"),
        (
            ["train", "segmentation", "--data", "d", "--out", "o", "--pretrain-epochs", "-1"],
            "--pretrain-epochs",
        ),
        (
            ["train", "grasp", "--data", "d", "--out", "o", "--threads", "0"],
            "--threads must be within 1..64, got 0",
        ),
        (
            ["train", "grasp", "--data", "d", "--out", "o", "--grasp-epochs", "0"],
            "--grasp-epochs must be >= 1",
        ),
    ],
)
def test_subcommand_ranges_are_one_line_errors(capsys, args, message):
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("houston: error: ") and message in err and len(err.splitlines()) == 1


@pytest.mark.parametrize(
    ("args", "named", "helps"),
    [
        (["nosuchcommand", "--help"], "'nosuchcommand'", "houston --help"),
        (["nosuchcommand"], "'nosuchcommand'", "houston --help"),
        (["bench", "nosuch", "--help"], "'bench nosuch'", "houston bench --help"),
    ],
)
def test_a_command_that_does_not_exist_is_one_line_and_exit_2_even_with_help(capsys, args, named, helps):
    with pytest.raises(SystemExit) as exc:
        main(args)
    assert exc.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and f"no command {named}" in lines[0] and f"(see `{helps}`)" in lines[0], lines


def _command_words() -> list[tuple[str, ...]]:
    """Every command as its words, groups expanded (`bench sim`), and the bare `houston`."""
    words: list[tuple[str, ...]] = [()]
    for name, target in COMMANDS.items():
        words += [(name, sub) for sub in target.commands] if isinstance(target, Group) else [(name,)]
    return words


@pytest.mark.slow
def test_help_into_a_closed_pipe_ends_quietly_for_every_command():
    # as `houston bench --help | head -1`: the reader gone before the page is written
    runs = []
    for words in [*((*w, "--help") for w in _command_words()), ("keys",)]:
        read, write = os.pipe()
        os.close(read)
        argv = [sys.executable, "-c", "from houston.server.cli import main; raise SystemExit(main())"]
        runs.append(
            (words, subprocess.Popen([*argv, *words], stdout=write, stderr=subprocess.PIPE, text=True))
        )
        os.close(write)
    for words, proc in runs:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode in (0, CLOSED_PIPE_STATUS), (words, proc.returncode, err)
        assert "Traceback" not in err and "Error" not in err, (words, err)
