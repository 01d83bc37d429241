"""What several commands' options share: their types with the help line (range or format), and
the checks that hold a value to it (one `HoustonError` line naming the option). Each command's
own options and checks are in its config dataclass."""

from __future__ import annotations

import importlib.util
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
import tyro

from houston.control.methods import MethodName
from houston.core.bench import ARM_NAMES, load_bench_config
from houston.core.errors import HoustonError
from houston.sim.cable_error import CableErrorConfig
from houston.sim.configurations import N_CONFIGURATIONS, StartConfiguration
from houston.sim.look import Look
from houston.sim.needle import needle_by_id

if TYPE_CHECKING:
    from houston.server.console.access import Access
    from houston.sim.world import SimWorld

__all__ = [
    "ArmName",
    "BenchFile",
    "CameraScale",
    "ConfigId",
    "LookOption",
    "MethodName",
    "NeedleId",
    "Scene",
    "Seed",
    "SignIn",
    "SignInOption",
    "at_least",
    "check_cable_scale",
    "check_camera_scale",
    "check_endpoint",
    "check_scene",
    "input_folder",
    "output_file",
    "output_folder",
    "positive",
    "sim_world",
    "training_extra",
]

# tyro needs the choices as a type; they are the bench's arm names.
ArmName = Literal[ARM_NAMES]  # type: ignore[valid-type]

ConfigId = Annotated[int, tyro.conf.arg(help=f"start configuration id, 0..{N_CONFIGURATIONS - 1}")]
NeedleId = Annotated[int, tyro.conf.arg(help="needle id, 1..4 (1: the training needle)")]
Seed = Annotated[int, tyro.conf.arg(help="random seed, an integer >= 0")]
Giver = Annotated[ArmName, tyro.conf.arg(help="the arm that presents the needle, PSM1 or PSM2")]
BenchFile = Annotated[
    Path | None, tyro.conf.arg(help="file path of a bench TOML; none: the shipped core/bench.toml")
]
CameraScale = Annotated[float, tyro.conf.arg(help="factor on every camera's resolution, in (0, 4]")]
# The renderer and look of the simulator's cameras, as `--renderer R --look SEED`.
LookOption = Annotated[Look, tyro.conf.arg(name="")]

_ENDPOINT = re.compile(r"[a-z][a-z0-9-]*/(?P<host>[^/]+):(?P<port>[0-9]{1,5})")

# What training and export need beyond the runtime, and how to install it.
TRAINING_MODULES = ("torch", "onnx", "onnxscript")
TRAINING_EXTRA = 'pip install -e ".[train]"'


def at_least(option: str, value: int, low: int) -> None:
    """HoustonError unless `value` >= `low`."""
    if value < low:
        raise HoustonError(f"--{option} must be >= {low}, got {value}")


def positive(option: str, value: float) -> None:
    """HoustonError unless `value` is a finite number > 0."""
    if not (np.isfinite(value) and value > 0):
        raise HoustonError(f"--{option} must be a positive number, got {value}")


def check_endpoint(option: str, value: str) -> None:
    """HoustonError unless `value` is a zenoh endpoint tcp/HOST:PORT."""
    match = _ENDPOINT.fullmatch(value)
    if match is None or not 1 <= int(match["port"]) <= 65535:
        raise HoustonError(f"--{option} must be a zenoh endpoint tcp/HOST:PORT, got {value!r}")


def check_scene(config: int = 0, needle: int = 1, seed: int = 0) -> None:
    """Check `--config`, `--needle` and `--seed` before anything is built."""
    StartConfiguration.from_id(config)
    needle_by_id(needle)
    at_least("seed", seed, 0)


def check_camera_scale(camera_scale: float) -> None:
    if not (np.isfinite(camera_scale) and 0 < camera_scale <= 4):
        raise HoustonError(f"--camera-scale must be in (0, 4], got {camera_scale}")


def check_cable_scale(cable_scale: float) -> None:
    CableErrorConfig().scaled(cable_scale)  # the one rule: ConfigError naming --cable-scale


def _writable(option: str, path: Path, folder: Path) -> None:
    """`folder`, or the nearest existing one above it where it is still to be made, is a folder
    this process may write in (`path`: the option's value, for the message)."""
    above = next(p for p in (folder, *folder.parents) if p.exists())
    if not above.is_dir():
        raise HoustonError(f"--{option} {path}: {above} is a file, not a folder")
    if not os.access(above, os.W_OK | os.X_OK):
        raise HoustonError(f"--{option} {path}: no permission to write in {above}")


def output_file(option: str, path: Path, new_folders: bool = False) -> None:
    """A file a command will write: not a folder, in a folder it may write in, which must exist
    unless the command makes it (`new_folders`)."""
    if path.is_dir():
        raise HoustonError(f"--{option} {path} is a folder; name a file")
    if not new_folders and not path.parent.exists():
        raise HoustonError(f"--{option} {path}: the folder {path.parent} does not exist")
    _writable(option, path, path.parent)  # a file where its folder should be, too


def output_folder(option: str, path: Path) -> None:
    """A folder a command writes into (made if new): not a file, and one it may write in."""
    if path.exists() and not path.is_dir():
        raise HoustonError(f"--{option} {path} is a file; name a folder")
    _writable(option, path, path)


def input_folder(option: str, path: Path) -> None:
    """A folder a command reads: it must exist (a command that only reads makes none)."""
    if not path.is_dir():
        what = "is a file, not a folder" if path.exists() else "does not exist"
        raise HoustonError(f"--{option} {path} {what}")


def training_extra(command: str) -> None:
    """Check that the `train` extra (torch, onnx, onnxscript) is installed, before `command`
    needs it: without it, one line saying how to install it. Found, not imported: torch's import
    takes seconds, and a command's other options are checked before it."""
    missing = []
    for module in TRAINING_MODULES:
        try:
            found = importlib.util.find_spec(module) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            missing.append(module)
    if missing:
        needed = ", ".join(missing)
        raise HoustonError(f"houston {command} needs {needed} (the train extra): {TRAINING_EXTRA}")


def sim_world(
    bench: Path | None, cable_scale: float = 1.0, camera_scale: float = 1.0, look: Look | None = None
) -> SimWorld:
    """The in-process simulator of bench file `bench` (none: the shipped one), its cable error
    and camera resolutions scaled, its cameras drawn in `look` (none: pybullet's)."""
    check_cable_scale(cable_scale)
    check_camera_scale(camera_scale)
    from houston.sim.cable_error import CableErrorConfig
    from houston.sim.world import SimOptions, SimWorld

    options = SimOptions(cable=CableErrorConfig().scaled(cable_scale), look=look or Look())
    bench_config = load_bench_config(bench)
    if camera_scale != 1.0:
        bench_config = bench_config.with_camera_scale(camera_scale)
    return SimWorld(bench_config, options)


@dataclass(frozen=True)
class Scene:
    """The scene a command starts in: start configuration, giver, needle and seed."""

    config: ConfigId = 0
    giver: Giver = "PSM1"
    needle: NeedleId = 1
    seed: Seed = 0

    def __post_init__(self) -> None:
        check_scene(self.config, self.needle, self.seed)


@dataclass(frozen=True)
class SignIn:
    """Who may open a page served off loopback (any --host but 127.0.0.1, ::1, localhost): every
    request signs in, as operator (acts) or viewer (watches). Without a password file, fresh tokens
    are printed as two URLs; on loopback, no sign-in unless a password file or TLS is given."""

    password_file: Path | None = None
    """file of lines `operator: SECRET`, `viewer: SECRET` (12+ chars, no spaces; chmod 600); none: tokens"""
    tls_cert: Path | None = None
    """PEM certificate (chain) the lab gives, to serve https with --tls-key; none: http"""
    tls_key: Path | None = None
    """PEM private key of --tls-cert"""

    def __post_init__(self) -> None:
        from houston.server.console.access import TlsFiles
        from houston.server.console.credentials import load_password_file

        if (self.tls_cert is None) != (self.tls_key is None):
            raise HoustonError("--tls-cert and --tls-key go together: the certificate and its private key")
        if self.tls_cert is not None and self.tls_key is not None:
            TlsFiles(self.tls_cert, self.tls_key)  # one line if missing or not loadable together
        if self.password_file is not None:
            load_password_file(self.password_file)  # one line if malformed

    def access(self, host: str) -> Access | None:
        """The sign-in of a page on `host`: None (open) on loopback with neither a password file nor
        TLS; else the password file's credentials or fresh tokens, over TLS if given."""
        from houston.server.console.access import Access, TlsFiles, is_loopback_host
        from houston.server.console.credentials import Credentials, load_password_file

        tls = TlsFiles(self.tls_cert, self.tls_key) if self.tls_cert and self.tls_key else None
        if self.password_file is not None:
            return Access(load_password_file(self.password_file), tls)
        if tls is None and is_loopback_host(host):
            return None
        return Access(Credentials.generate(), tls)


# Sign-in options as `--password-file F --tls-cert C --tls-key K`.
SignInOption = Annotated[SignIn, tyro.conf.arg(name="")]
