"""The `houston` command line: one entry point, one subcommand per job. Each command is a frozen
dataclass of its options (help lines: its field docstrings; ranges and formats: its
`__post_init__`, or the config dataclass it takes whole) with a `run()`; they live one module per
command group beside this one, which holds the table of commands and the parsing."""

from __future__ import annotations

import contextlib
import io
import itertools
import logging
import os
import re
import signal
import sys
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Protocol, Union

if os.path.basename(sys.argv[0]) == "houston":
    # Ctrl-C while the modules below load (seconds on a busy machine) ends quietly: nothing runs yet.
    signal.signal(signal.SIGINT, lambda *_: os._exit(130))

import tyro

from houston.core.errors import HoustonError, Interrupted
from houston.core.interrupts import note_interrupt
from houston.core.threads import one_blas_thread
from houston.server.cli.bench import (
    BenchBus,
    BenchConsole,
    BenchDeadlines,
    BenchFaults,
    BenchGrasp,
    BenchLook,
    BenchPerception,
    BenchRegistration,
    BenchSignIn,
    BenchSim,
)
from houston.server.cli.calibrate import Calibrate
from houston.server.cli.console import Console, Drive
from houston.server.cli.data import Collect, Datagen, Estimate
from houston.server.cli.evaluate import Eval
from houston.server.cli.lab import Lab
from houston.server.cli.label import LabelMasks, LabelStatus
from houston.server.cli.options import MethodName
from houston.server.cli.robot import Keys, Robot
from houston.server.cli.simulator import Demo, Grid, Handover, Sim, Snapshot, Urdf
from houston.server.cli.train import Export, TrainGrasp, TrainSegmentation

__all__ = [
    "COMMANDS",
    "Command",
    "Group",
    "MethodName",
    "main",
    "parse",
    "unknown_command",
    "usage_error_line",
]


class Command(Protocol):
    """A parsed command: its options, checked; `run` does the job."""

    def run(self) -> None: ...


@dataclass(frozen=True)
class Group:
    """A command with subcommands of its own, e.g. `houston bench sim`."""

    help: str
    commands: dict[str, type[Command]]


COMMANDS: dict[str, type[Command] | Group] = {
    "console": Console,
    "demo": Demo,
    "grid": Grid,
    "sim": Sim,
    "robot": Robot,
    "keys": Keys,
    "datagen": Datagen,
    "train": Group(
        "Train the segmentation network or the grasp-policy ensembles.",
        {"segmentation": TrainSegmentation, "grasp": TrainGrasp},
    ),
    "export": Export,
    "collect": Collect,
    "handover": Handover,
    "eval": Eval,
    "drive": Drive,
    "estimate": Estimate,
    "lab": Lab,
    "label": Group(
        "Label a lab's own images: the needle's masks on stereo snapshots.",
        {"masks": LabelMasks, "status": LabelStatus},
    ),
    "bench": Group(
        "Print performance figures of the simulator, the bus, perception, the console, a lab look,"
        " the grasp policies or the sign-in gate.",
        {
            "sim": BenchSim,
            "bus": BenchBus,
            "perception": BenchPerception,
            "console": BenchConsole,
            "faults": BenchFaults,
            "deadlines": BenchDeadlines,
            "look": BenchLook,
            "grasp": BenchGrasp,
            "registration": BenchRegistration,
            "signin": BenchSignIn,
        },
    ),
    "calibrate": Calibrate,
    "snapshot": Snapshot,
    "urdf": Urdf,
}


def _constant(value: Any) -> Any:
    """A factory that always gives `value` (a nested group's subcommand type)."""
    return lambda: value


_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_BOX_SIDES = "│ "
_BOX_TITLE = re.compile(r"╭─ (?P<title>.+?) ─")
_RULE = re.compile(r"[─-]{3,}")
_HELP_COMMAND = re.compile(r"houston(?: [\w-]+)* --help")


def usage_error_line(text: str) -> str:
    """A usage error as tyro prints it (a title, the message, where the help is; in a box, or
    without one under rules of dashes) in one line: the message's first paragraph, the title
    where the message lacks it (a title "... error" adds nothing), the help command."""
    lines = [_ANSI.sub("", line).strip().strip(_BOX_SIDES) for line in text.splitlines()]
    titles = [m["title"] for line in lines if (m := _BOX_TITLE.match(line))]
    body = [line for line in lines if not line.startswith(("╭", "╰"))]
    filled = [i for i, line in enumerate(body) if line]
    if not titles and len(filled) > 1 and _RULE.fullmatch(body[filled[1]]):  # a title over a rule
        titles, body = [body[filled[0]]], body[filled[1] + 1 :]
    in_message = itertools.dropwhile(lambda line: not line, body)
    first = list(itertools.takewhile(lambda line: bool(line) and not _RULE.fullmatch(line), in_message))
    message = " ".join(" ".join(first or body).split())
    title = titles[0] if titles else ""
    if title and not title.lower().endswith("error") and title.lower() not in message.lower():
        message = f"{title.lower()}: {message}"
    helps = _HELP_COMMAND.findall(" ".join(body))
    return f"{message} (see `{helps[-1]}`)" if helps else message


def unknown_command(argv: list[str]) -> str | None:
    """What is wrong with `argv`'s command words, if one names no command (`houston nosuch
    --help` would otherwise print the top-level help and exit 0): None when they are right. The
    words before a command's own options: the command, and a group's subcommand."""
    level: Mapping[str, type[Command] | Group] = COMMANDS
    path = ["houston"]
    if any(word.startswith("--tyro-") for word in argv):
        return None  # tyro's own options (shell completion), whose values are not commands
    for word in argv:
        if word.startswith("-"):
            continue  # above a command only -h / --help, which take no value
        target = level.get(word)
        if target is None:
            named, helps = " ".join([*path[1:], word]), " ".join(path)
            return f"no command {named!r}; {helps}'s commands are {', '.join(level)} (see `{helps} --help`)"
        if not isinstance(target, Group):
            return None
        level, path = target.commands, [*path, word]
    return None


def parse(argv: list[str] | None) -> Command:
    """The command line parsed into the command to run, its options checked (a HoustonError
    otherwise); a usage error is one line on stderr and then the SystemExit tyro gives (status 2)."""
    problem = unknown_command(sys.argv[1:] if argv is None else argv)
    if problem is not None:
        print(f"houston: error: {problem}", file=sys.stderr)
        raise SystemExit(2)
    captured = io.StringIO()
    try:
        with contextlib.redirect_stderr(captured):
            command = tyro.cli(_subcommands(COMMANDS), args=argv, prog="houston")
    except SystemExit as exc:
        if not exc.code:
            sys.stderr.write(captured.getvalue())
            raise
        print(f"houston: error: {usage_error_line(captured.getvalue())}", file=sys.stderr)
        raise SystemExit(exc.code) from None
    sys.stderr.write(captured.getvalue())  # tyro's warnings, if any
    return command


def _subcommands(commands: Mapping[str, type[Command] | Group]) -> Any:
    """The Union type tyro turns into `commands` as subcommands, groups nested."""
    arms: list[Any] = []
    for name, target in commands.items():
        if isinstance(target, Group):
            nested = _subcommands(target.commands)
            marker = tyro.conf.subcommand(
                name, description=target.help, constructor_factory=_constant(nested)
            )
        else:
            arms.append(Annotated[target, tyro.conf.subcommand(name)])
            continue
        arms.append(Annotated[Any, marker])
    return Union[tuple(arms)]  # noqa: UP007 (a Union built at run time)


def _keyboard_interrupt(signum: int, _frame: object) -> None:
    """Ctrl-C before a command installs its own handling: noted, then KeyboardInterrupt."""
    note_interrupt(signum)
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `houston` console script (argv None: sys.argv); the exit status: 0, 2
    for a HoustonError (one line; a usage error: one line, then SystemExit(2)), 130 for Ctrl-C
    or SIGTERM (one line)."""
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    signal.signal(signal.SIGINT, _keyboard_interrupt)
    one_blas_thread()
    code = 0
    try:
        parse(argv).run()
    except (Interrupted, KeyboardInterrupt) as exc:
        print(f"houston: interrupted ({exc})" if str(exc) else "houston: interrupted", file=sys.stderr)
        code = 130
        left = [t for t in threading.enumerate() if not t.daemon and t is not threading.main_thread()]
        if argv is None and (left or isinstance(exc, Interrupted)):
            # The process's own command line, closed in order already (Interrupted comes after
            # the command's own shutdown): threads an interrupted startup left behind (a web
            # server, a bus session) and a slow interpreter teardown must not hold the exit up.
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    except HoustonError as exc:
        print(f"houston: error: {exc}", file=sys.stderr)
        code = 2
    except BrokenPipeError:
        # The reader went away (`houston --help | head`): nothing more to say, to anyone.
        _discard_stdout()
        code = CLOSED_PIPE_STATUS
    return code


CLOSED_PIPE_STATUS = 128 + signal.SIGPIPE
"""The exit status when standard output's reader has gone, as a tool that SIGPIPE ends has."""


def _discard_stdout() -> None:
    """Point standard output at /dev/null, so that the interpreter's last flush of what could
    not be written adds no second error."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
