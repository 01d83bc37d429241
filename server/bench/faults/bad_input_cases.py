"""The rows of the fault suite's "bad input to every command" case (`bad_input`): each row
(`BadInput`) names the command, what is bad about its input, its arguments with `{field}`
placeholders for the bad files `bad_input.BadFiles` names, the text its error must contain and
the exit status it must give (`REFUSED`: 2; `WARNED`: 0, input only worth a warning).
`BAD_INPUTS` holds at least one row for every command.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "BAD_INPUTS",
    "DAMAGED_JSONL",
    "DAMAGED_PNG",
    "DAMAGED_RUN",
    "DAMAGED_TOML",
    "DAMAGED_WEIGHTS",
    "DAMAGED_YAML",
    "MISSING",
    "NEEDLE_RADIUS_M",
    "NO_PERMISSION",
    "OUT_OF_RANGE",
    "PORT_IN_USE",
    "REFUSED",
    "SWAPPED",
    "UNKNOWN_NAME",
    "UNKNOWN_OPTION",
    "UNREADABLE",
    "WARNED",
    "WRONG_TYPE",
    "BadInput",
]

# The exit status of a refused input (the CLI's HoustonError and usage errors); 0: a warning only.
REFUSED = 2
WARNED = 0
# The needle radius (m, as text) the `houston estimate` rows pass.
NEEDLE_RADIUS_M = "0.0125"
# What each bad input is, as the figures group them.
MISSING = "missing file"
UNREADABLE = "unreadable file"
WRONG_TYPE = "wrong type"
OUT_OF_RANGE = "out-of-range id"
UNKNOWN_NAME = "unknown name"
UNKNOWN_OPTION = "unknown or missing option"
DAMAGED_TOML = "damaged TOML"
DAMAGED_YAML = "damaged YAML"
DAMAGED_PNG = "damaged PNG"
DAMAGED_WEIGHTS = "damaged weights"
DAMAGED_JSONL = "damaged JSONL"
DAMAGED_RUN = "damaged run.json"
SWAPPED = "swapped stereo pair"
PORT_IN_USE = "port in use"
NO_PERMISSION = "no permission"


@dataclass(frozen=True)
class BadInput:
    """One bad invocation: the command's words (a group's subcommand included), what is bad
    (`kind`, and `what` for the row's name), its arguments and the text the error must contain
    (both with `BadFiles` placeholders), and the exit status it must give."""

    command: tuple[str, ...]
    kind: str
    what: str
    args: tuple[str, ...]
    expect: str
    status: int = REFUSED

    @property
    def name(self) -> str:
        """The row's name in the figures: the command's words and what is bad."""
        return f"{' '.join(self.command)} {self.what}"


def _estimate(kind: str, what: str, expect: str, **files: str) -> BadInput:
    """`houston estimate` on the rendered pair with some of its four files replaced."""
    paths = {
        "left": "{left_png}",
        "right": "{right_png}",
        "left-info": "{left_yaml}",
        "right-info": "{right_yaml}",
    }
    paths.update((option.replace("_", "-"), path) for option, path in files.items())
    args = [a for option, path in paths.items() for a in (f"--{option}", path)]
    return BadInput(("estimate",), kind, what, (*args, "--radius", NEEDLE_RADIUS_M), expect)


BAD_INPUTS: tuple[BadInput, ...] = (
    BadInput(("console",), PORT_IN_USE, "--port (taken)", ("--port", "{port}"), "port {port}"),
    BadInput(("console",), UNKNOWN_NAME, "--method nope", ("--method", "nope"), "--method"),
    BadInput(
        ("console",),
        MISSING,
        "--password-file (missing)",
        ("--host", "127.0.0.2", "--password-file", "{missing}"),
        "{missing}",
    ),
    BadInput(
        ("console",),
        NO_PERMISSION,
        "--demos (not writable)",
        ("--port", "0", "--demos", "{blocked}"),
        "{blocked}",
    ),
    BadInput(("demo",), OUT_OF_RANGE, "--config 999", ("--config", "999"), "configuration id 999"),
    BadInput(("demo",), UNKNOWN_NAME, "--giver PSM3", ("--giver", "PSM3"), "'PSM3'"),
    BadInput(("demo",), DAMAGED_TOML, "--bench (damaged)", ("--bench", "{bad_toml}"), "{bad_toml}"),
    BadInput(("grid",), WRONG_TYPE, "--cable-scale abc", ("--cable-scale", "abc"), "--cable-scale"),
    BadInput(("grid",), MISSING, "--bench (missing)", ("--bench", "{missing}"), "{missing}"),
    BadInput(("sim",), UNREADABLE, "--bench (unreadable)", ("--bench", "{unreadable}"), "{unreadable}"),
    BadInput(
        ("sim",), WRONG_TYPE, "--realtime-factor fast", ("--realtime-factor", "fast"), "--realtime-factor"
    ),
    BadInput(("robot",), MISSING, "--bench (missing)", ("--bench", "{missing}"), "{missing}"),
    BadInput(("keys",), UNKNOWN_OPTION, "--bogus", ("--bogus",), "--bogus"),
    BadInput(("datagen",), NO_PERMISSION, "--out (not writable)", ("--out", "{blocked}"), "{blocked}"),
    BadInput(
        ("train", "segmentation"),
        MISSING,
        "--data (missing)",
        ("--data", "{missing}", "--out", "{work}/seg.pt"),
        "{missing}",
    ),
    BadInput(
        ("train", "segmentation"),
        NO_PERMISSION,
        "--out (not writable)",
        ("--data", "{empty}", "--out", "{blocked}.pt"),
        "{blocked}.pt",
    ),
    BadInput(
        ("train", "grasp"),
        MISSING,
        "--data (missing)",
        ("--data", "{missing}", "--out", "{work}/g"),
        "{missing}",
    ),
    BadInput(
        ("train", "grasp"),
        MISSING,
        "--from (missing)",
        ("--data", "{empty}", "--out", "{work}/g", "--from", "{missing}"),
        "{missing}",
    ),
    BadInput(
        ("train", "grasp"),
        NO_PERMISSION,
        "--out (not writable)",
        ("--data", "{empty}", "--out", "{blocked}"),
        "{blocked}",
    ),
    BadInput(("collect",), NO_PERMISSION, "--out (not writable)", ("--out", "{blocked}"), "{blocked}"),
    BadInput(("collect",), UNKNOWN_NAME, "--arms PSM3", ("--out", "{work}/c", "--arms", "PSM3"), "'PSM3'"),
    BadInput(("handover",), OUT_OF_RANGE, "--config 999", ("--config", "999"), "configuration id 999"),
    BadInput(("handover",), UNKNOWN_NAME, "--method nope", ("--method", "nope"), "--method"),
    BadInput(
        ("eval",), WRONG_TYPE, "--trials abc", ("single", "--out", "{work}/e", "--trials", "abc"), "--trials"
    ),
    BadInput(
        ("eval",), OUT_OF_RANGE, "--workers 0", ("single", "--out", "{work}/e", "--workers", "0"), "--workers"
    ),
    BadInput(("eval",), NO_PERMISSION, "--out (not writable)", ("single", "--out", "{blocked}"), "{blocked}"),
    BadInput(
        ("eval",), MISSING, "why of a folder with no trials", ("why", "--out", "{work}"), "no finished trials"
    ),
    BadInput(
        ("eval",),
        DAMAGED_RUN,
        "single into a damaged run",
        ("single", "--out", "{run_damaged}", "--trials", "1", "--configs", "0", "--methods", "open_loop"),
        "run.json is damaged",
    ),
    BadInput(
        ("eval",), DAMAGED_RUN, "report of a damaged run", ("report", "--out", "{run_damaged}"), "run.json"
    ),
    BadInput(
        ("eval",),
        DAMAGED_JSONL,
        "report of damaged results lines",
        ("report", "--out", "{run_lines}"),
        "skipped 3 damaged line(s)",
        WARNED,
    ),
    BadInput(
        ("eval",),
        MISSING,
        "report --compare (missing)",
        ("report", "--out", "{run_lines}", "--compare", "{missing}"),
        "{missing}",
    ),
    BadInput(("drive",), OUT_OF_RANGE, "reset:99", ("reset:99",), "reset:99"),
    BadInput(("drive",), WRONG_TYPE, "--timeout-s soon", ("--timeout-s", "soon"), "--timeout-s"),
    _estimate(MISSING, "--left (missing)", "{missing}", left="{missing}"),
    _estimate(DAMAGED_PNG, "--right (not an image)", "{bad_png}", right="{bad_png}"),
    _estimate(UNREADABLE, "--left-info (unreadable)", "{unreadable}", left_info="{unreadable}"),
    _estimate(DAMAGED_YAML, "--left-info (not YAML)", "{bad_yaml}", left_info="{bad_yaml}"),
    _estimate(
        DAMAGED_YAML, "--right-info (bad distortion)", "{bad_distortion}", right_info="{bad_distortion}"
    ),
    _estimate(SWAPPED, "left and right swapped", "look swapped", left="{right_png}", right="{left_png}"),
    BadInput(("bench", "sim"), MISSING, "--bench-file (missing)", ("--bench-file", "{missing}"), "{missing}"),
    BadInput(("bench", "bus"), WRONG_TYPE, "--duration-s long", ("--duration-s", "long"), "--duration-s"),
    BadInput(
        ("bench", "perception"),
        DAMAGED_WEIGHTS,
        "--weights (not a checkpoint)",
        ("--weights", "{bad_weights}"),
        "{bad_weights}",
    ),
    BadInput(
        ("bench", "perception"),
        UNREADABLE,
        "--weights (unreadable)",
        ("--weights", "{unreadable}"),
        "{unreadable}",
    ),
    BadInput(("bench", "console"), OUT_OF_RANGE, "--configs 99", ("--configs", "99"), "--configs"),
    BadInput(("bench", "faults"), OUT_OF_RANGE, "--eval-kills 0", ("--eval-kills", "0"), "--eval-kills"),
    BadInput(("bench", "deadlines"), OUT_OF_RANGE, "--hogs 17", ("--hogs", "17"), "--hogs"),
    BadInput(("bench", "look"), OUT_OF_RANGE, "--look -1", ("--look", "-1"), "--look"),
    BadInput(("bench", "grasp"), MISSING, "--data (missing)", ("--data", "{missing}"), "{missing}"),
    BadInput(("bench", "registration"), OUT_OF_RANGE, "--files 0", ("--files", "0"), "--files"),
    BadInput(("bench", "signin"), OUT_OF_RANGE, "--tries 0", ("--tries", "0"), "--tries"),
    BadInput(
        ("label", "masks"),
        MISSING,
        "--pairs (missing)",
        ("--pairs", "{missing}", "--out", "{work}/l"),
        "{missing}",
    ),
    BadInput(("label", "status"), MISSING, "--out (missing)", ("--out", "{missing}"), "{missing}"),
    BadInput(
        ("calibrate",),
        OUT_OF_RANGE,
        "--max-rms-mm 0",
        ("--out", "{work}/bench.toml", "--max-rms-mm", "0"),
        "--max-rms-mm",
    ),
    BadInput(
        ("calibrate",),
        MISSING,
        "--bench (missing)",
        ("--out", "{work}/b.toml", "--bench", "{missing}"),
        "{missing}",
    ),
    BadInput(
        ("calibrate",),
        OUT_OF_RANGE,
        "--square-m 0.5",
        ("--out", "{work}/b.toml", "--square-m", "0.5"),
        "square",
    ),
    BadInput(
        ("calibrate",),
        UNKNOWN_OPTION,
        "--robot without --connect",
        ("--out", "{work}/b.toml", "--robot"),
        "--robot",
    ),
    BadInput(("lab",), OUT_OF_RANGE, "--curve 300", ("--data", "{work}/lab", "--curve", "300"), "--curve"),
    BadInput(
        ("lab",),
        MISSING,
        "--beside (missing)",
        ("--data", "{work}/lab", "--beside", "{missing}"),
        "{missing}",
    ),
    BadInput(("sim",), UNKNOWN_NAME, "--renderer blender", ("--renderer", "blender"), "--renderer"),
    BadInput(
        ("snapshot",), NO_PERMISSION, "--out (not writable)", ("--out", "{blocked}.png"), "{blocked}.png"
    ),
    BadInput(("urdf",), NO_PERMISSION, "--out (not writable)", ("--out", "{blocked}.urdf"), "{blocked}.urdf"),
    BadInput(("urdf",), UNKNOWN_OPTION, "without --out", (), "--out"),
    BadInput(
        ("export",),
        DAMAGED_WEIGHTS,
        "--weights (not a checkpoint)",
        ("onnx", "--weights", "{bad_weights}"),
        "{bad_weights}",
    ),
)
