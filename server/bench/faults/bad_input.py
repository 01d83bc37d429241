"""The fault suite's "bad input to every command" case: every `houston` command run once or more
as a subprocess with bad input, each expected to refuse it at once, before any simulation or
training starts: exit status 2, the last non-empty line of stderr naming the problem, no
traceback. Input that is only worth a warning (damaged lines of a results file) exits 0 with a
warning line that names it.

The bad inputs are made once per run in a temporary folder (`BadFiles`): a missing path, an
unreadable file, damaged TOML / YAML / PNG / weights / run folders, a real rendered stereo pair
with its camera_info files (passed swapped), an `--out` that cannot be written, a held port.
Each row (`BadInput`, in `bad_input_cases`) names the command, its arguments with `{field}`
placeholders for those files, and the text its error must contain.
"""

from __future__ import annotations

import json
import socket
import stat
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from pathlib import Path

from ruamel.yaml import YAML

from houston.server.bench.fault_case import FaultResult
from houston.server.bench.faults.bad_input_cases import BAD_INPUTS, REFUSED, WARNED, BadInput

__all__ = ["BadFiles", "Outcome", "bad_input_case", "check", "make_bad_files", "run_row"]

# Invocations run at once (the machine has two cores) and the most one may take (s): each
# fails before any work, so only Python's start-up and imports (seconds) count.
PARALLEL = 2
INVOCATION_TIMEOUT_S = 120.0
# The rendered pair's cameras, as a factor on the bench's resolution, and the scene drawn.
PAIR_CAMERA_SCALE = 0.5
PAIR_CONFIG = 9
PAIR_SEED = 4
# Three results lines `houston eval report` skips with a warning: not UTF-8, not an object, no fields.
DAMAGED_LINES = b'\x89\xffgarbage\n[1, 2]\n{"key": "x"}\n'


@dataclass(frozen=True)
class BadFiles:
    """The bad (and the good) inputs in one temporary folder, as paths (text) and a port; rows
    name them as `{field}` in their arguments and expected text."""

    work: str  # a folder for outputs that are never written
    missing: str  # a path where nothing is
    unreadable: str  # a file chmod 000, or a folder where root reads chmod 000 files anyway
    blocked: str  # an --out that cannot be written: in a read-only folder, or (root) under a file
    empty: str  # an empty folder
    bad_toml: str
    bad_yaml: str  # not YAML at all
    bad_distortion: str  # a camera_info whose distortion_coefficients are not numbers
    bad_png: str  # bytes that are not an image
    bad_weights: str  # bytes that are not a checkpoint
    left_png: str  # a rendered, rectified stereo pair and its camera_info files
    right_png: str
    left_yaml: str
    right_yaml: str
    run_damaged: str  # an eval folder with a finished trial and a damaged run.json
    run_lines: str  # an eval folder with a finished trial and three damaged results lines
    port: int  # a port a socket of this process listens on
    unreadable_as: str  # how `unreadable` is unreadable here
    blocked_as: str  # how `blocked` cannot be written here

    def fill(self, text: str) -> str:
        """`text` with its `{field}` placeholders replaced."""
        return text.format(**{f.name: getattr(self, f.name) for f in fields(self)})


@dataclass(frozen=True)
class Outcome:
    """What one invocation did: its exit status (None: timed out), stderr's last non-empty
    line, whether a traceback showed, whether it held, and its wall time (s)."""

    row: BadInput
    status: int | None
    last_line: str
    traceback: bool
    held: bool
    wall_s: float


def _unreadable(path: Path) -> str:
    """Make `path` unreadable: chmod 000, or where that does not stop this process reading (root),
    a folder where a file is expected. Returns how."""
    path.write_text("bench = 1\n")
    path.chmod(0)
    try:
        path.read_bytes()
    except PermissionError:
        return "chmod 000"
    path.unlink()
    path.mkdir()
    return "a folder (chmod 000 does not stop this user reading)"


def _blocked(root: Path) -> tuple[Path, str]:
    """An --out that cannot be written: in a read-only folder, or where that does not stop this
    process writing (root), under a file. Returns it and how."""
    folder = root / "read_only"
    folder.mkdir()
    folder.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        (folder / "probe").touch()
    except PermissionError:
        return folder / "out", "a read-only folder"
    (folder / "probe").unlink()
    (root / "a_file").write_text("")
    return root / "a_file" / "out", "under a file (a read-only folder does not stop this user)"


def _finished_trial() -> dict[str, object]:
    """A results line of one finished trial, as `houston eval` writes it."""
    return {
        "key": "single/houston/c0/PSM1/n1/p0",
        "suite": "single",
        "method": "houston",
        "config_id": 0,
        "giver": "PSM1",
        "needle_id": 1,
        "index": 0,
        "repeat": 1,
        "success": True,
        "failure_mode": None,
        "failure_phase": None,
        "perceived_success": True,
        "handovers": 1,
        "sim_s_per_handover": 3.0,
    }


def _run_folder(root: Path, run_json: bytes, damaged_lines: bytes) -> Path:
    """An eval folder with one finished trial after `damaged_lines`, and `run_json`."""
    from houston.server.recordings.results import RESULTS, RUN

    root.mkdir()
    (root / RESULTS).write_bytes(damaged_lines + json.dumps(_finished_trial()).encode() + b"\n")
    (root / RUN).write_bytes(run_json)
    return root


def _render_pair(root: Path) -> dict[str, str]:
    """A rectified stereo pair rendered by the simulator, with its camera_info files."""
    import cv2

    from houston.core.bench import load_bench_config
    from houston.perception.calibration_yaml import write_camera_info
    from houston.sim.world import SimWorld

    world = SimWorld(load_bench_config().with_camera_scale(PAIR_CAMERA_SCALE))
    try:
        world.reset(PAIR_CONFIG, seed=PAIR_SEED)
        paths: dict[str, str] = {}
        for side in ("left", "right"):
            camera = f"stereo_{side}"
            image, info = root / f"{side}.png", root / f"{side}.yaml"
            cv2.imwrite(str(image), cv2.cvtColor(world.render(camera).rgb, cv2.COLOR_RGB2BGR))
            write_camera_info(world.cameras[camera].info, info)
            paths |= {f"{side}_png": str(image), f"{side}_yaml": str(info)}
    finally:
        world.close()
    return paths


def make_bad_files(root: Path, port: int) -> BadFiles:
    """Every input of `BAD_INPUTS` under `root` (an empty folder); `port`: a port held open."""
    for name in ("work", "empty"):
        (root / name).mkdir()
    (root / "bad.toml").write_text("not = [valid toml\n")
    (root / "bad.yaml").write_text("image_width: [1, 2\n  : :\n")
    (root / "bad.png").write_bytes(b"hello, not a PNG")
    (root / "junk.pt").write_bytes(b"hello, not a checkpoint")
    pair = _render_pair(root)
    yaml = YAML(typ="safe")
    info = yaml.load(Path(pair["right_yaml"]).read_text())
    yaml.dump(info | {"distortion_coefficients": {"data": ["not", "numbers"]}}, root / "distortion.yaml")
    unreadable_as = _unreadable(root / "unreadable.toml")
    blocked, blocked_as = _blocked(root)
    run_json = json.dumps({"seed": 0, "sessions": []}).encode()
    return BadFiles(
        work=str(root / "work"),
        missing=str(root / "missing"),
        unreadable=str(root / "unreadable.toml"),
        blocked=str(blocked),
        empty=str(root / "empty"),
        bad_toml=str(root / "bad.toml"),
        bad_yaml=str(root / "bad.yaml"),
        bad_distortion=str(root / "distortion.yaml"),
        bad_png=str(root / "bad.png"),
        bad_weights=str(root / "junk.pt"),
        run_damaged=str(_run_folder(root / "run_damaged", b"{not json", b"")),
        run_lines=str(_run_folder(root / "run_lines", run_json, DAMAGED_LINES)),
        port=port,
        unreadable_as=unreadable_as,
        blocked_as=blocked_as,
        **pair,
    )


def check(row: BadInput, files: BadFiles, status: int | None, stdout: str, stderr: str) -> bool:
    """Whether an invocation did what its row expects: the status, no traceback, and the
    expected text in stderr's last non-empty line (a warning: in any line of stderr)."""
    expect = files.fill(row.expect)
    lines = [line for line in stderr.splitlines() if line.strip()]
    named = (lines[-1:] if row.status == REFUSED else lines) or [""]
    return status == row.status and "Traceback" not in stdout + stderr and any(expect in x for x in named)


def run_row(row: BadInput, files: BadFiles, cwd: Path) -> Outcome:
    """Run one row's invocation as `python -m houston.server.cli ...` and judge it."""
    argv = [sys.executable, "-m", "houston.server.cli", *row.command, *(files.fill(a) for a in row.args)]
    t0 = time.monotonic()
    try:
        done = subprocess.run(
            argv,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            capture_output=True,
            text=True,
            errors="replace",
            timeout=INVOCATION_TIMEOUT_S,
        )
        status, stdout, stderr = done.returncode, done.stdout, done.stderr
    except subprocess.TimeoutExpired as exc:
        status = None
        stdout, stderr = (_text(s) for s in (exc.stdout, exc.stderr))
    lines = [line for line in stderr.splitlines() if line.strip()]
    return Outcome(
        row,
        status,
        lines[-1] if lines else "",
        "Traceback" in stdout + stderr,
        check(row, files, status, stdout, stderr),
        time.monotonic() - t0,
    )


def _text(output: bytes | str | None) -> str:
    """What a timed-out invocation had printed, as text (it may be bytes, or None)."""
    if isinstance(output, bytes):
        return output.decode(errors="replace")
    return output or ""


def _restore_modes(root: Path) -> None:
    """Give back the owner's permissions under `root`, so that it can be removed."""
    for path in (root, *root.rglob("*")):
        if not path.is_symlink():
            path.chmod(path.stat().st_mode | stat.S_IRWXU)


def bad_input_case(rows: tuple[BadInput, ...] = BAD_INPUTS, parallel: int = PARALLEL) -> FaultResult:
    """Every row's invocation, `parallel` at a time; held when every one did what it expects."""
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="houston-bad-input-") as tmp, socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        root = Path(tmp)
        try:
            files = make_bad_files(root, held.getsockname()[1])
            with ThreadPoolExecutor(parallel) as pool:
                outcomes = list(pool.map(lambda row: run_row(row, files, root / "work"), rows))
        finally:
            _restore_modes(root)
    failing = [f"{o.row.name} (status {o.status}: {o.last_line[:120]!r})" for o in outcomes if not o.held]
    return FaultResult(
        "bad input to every command",
        not failing,
        {
            "commands": str(len({r.command for r in rows})),
            "invocations": str(len(rows)),
            "exit 2 with one line": str(sum(o.held and o.row.status == REFUSED for o in outcomes)),
            "warnings, exit 0": str(sum(o.held and o.row.status == WARNED for o in outcomes)),
            "tracebacks": str(sum(o.traceback for o in outcomes)),
            "kinds": str(len({r.kind for r in rows})),
            "unreadable file": files.unreadable_as,
            "unwritable --out": files.blocked_as,
            "slowest s": f"{max(o.wall_s for o in outcomes):.1f}",
            "wall s": f"{time.monotonic() - t0:.0f}",
            "failing": ", ".join(failing) or "none",
        },
    )
