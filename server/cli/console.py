"""Commands of the operator console: `console` (serve it, on the simulator or a robot) and `drive`
(press its buttons from a script, as a browser would)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import tyro

from houston.core.bench import load_bench_config
from houston.core.errors import HoustonError
from houston.server.bus.zenoh_session import DEFAULT_ENDPOINT
from houston.server.cli.options import (
    BenchFile,
    LookOption,
    MethodName,
    SignIn,
    SignInOption,
    check_endpoint,
    input_folder,
    output_folder,
    positive,
)
from houston.sim.configurations import N_CONFIGURATIONS
from houston.sim.look import Look

__all__ = ["DRIVE_BUTTONS", "Console", "Drive"]


@dataclass(frozen=True)
class Console:
    """The operator console in the browser. By default it starts the simulator as a bus node and
    serves http://127.0.0.1:8080; `--robot` connects to a dVRK on the bus (`--connect`) instead.
    Labelled demonstrations go to DEMOS. Off loopback every browser signs in (printed token URLs or
    `--password-file`), as operator or viewer. Ctrl-C or SIGTERM stops the console and its
    simulator node within 2 s."""

    robot: bool = False
    """connect to a dVRK on the bus instead of starting the simulator"""
    connect: str = ""
    """bus endpoint, tcp/HOST:PORT; empty: tcp/127.0.0.1:7447 with --robot, else a free local port"""
    host: str = "127.0.0.1"
    """address to serve on, an IP address or host name; not 127.0.0.1, ::1, localhost: browsers sign in"""
    port: int = 8080
    """TCP port to serve on, 0..65535 (0: any free port, printed); a taken port is an error"""
    method: MethodName = "houston"
    """the method the console starts with, a name of the methods registry (the Run tab changes it)"""
    demos: Path | None = None
    """folder for labelled demonstrations; none: $XDG_DATA_HOME/houston/demos (~/.local/share/...)"""
    bench: BenchFile = None
    look: LookOption = field(default_factory=Look)
    """(with the simulator) the renderer and look of its cameras"""
    pairs: Path | None = None
    """folder of stereo snapshots to label on the Masks tab (with --labels); none: no Masks tab"""
    labels: Path | None = None
    """folder the Masks tab's labels go to (`houston label masks --out`), with --pairs"""
    sign_in: SignInOption = field(default_factory=SignIn)

    def __post_init__(self) -> None:
        if self.connect:
            check_endpoint("connect", self.connect)
        if not 0 <= self.port <= 65535:
            raise HoustonError(f"--port must be in 0..65535 (0: any free port), got {self.port}")
        if (self.pairs is None) != (self.labels is None):
            raise HoustonError(
                "--pairs and --labels go together: the snapshots to label and where the labels go"
            )
        if self.pairs is not None and self.labels is not None:
            input_folder("pairs", self.pairs)
            output_folder("labels", self.labels)

    def run(self) -> None:
        from houston.server.bus.local_rig import free_local_port
        from houston.server.console.launch import ConsoleLaunch, run_console, serving_port
        from houston.server.data_dir import default_demos_dir

        port = serving_port(self.host, self.port)
        load_bench_config(self.bench)  # a bad bench file is one line before anything starts
        if self.demos is not None:
            output_folder("demos", self.demos)
        endpoint = self.connect or (DEFAULT_ENDPOINT if self.robot else f"tcp/127.0.0.1:{free_local_port()}")
        demos = self.demos or default_demos_dir()
        launch = ConsoleLaunch(
            self.robot,
            endpoint,
            self.host,
            port,
            self.method,
            demos,
            self.bench,
            self.look,
            self.pairs,
            self.labels,
            self.sign_in.access(self.host),
        )
        run_console(launch)


DRIVE_BUTTONS = {
    "reset": "Reset",
    "acquire": "Acquire",
    "present": "Present",
    "position": "Position",
    "grasp": "Grasp",
    "handover": "Full handover",
    "stop": "Stop",
}


def _drive_action(action: str) -> tuple[str, int | None]:
    """`reset[:CONFIG]` or another button name, checked before the console is touched."""
    name, colon, arg = action.partition(":")
    if name not in DRIVE_BUTTONS:
        raise HoustonError(f"unknown action {name!r}; expected one of {', '.join(DRIVE_BUTTONS)}")
    if not colon:
        return name, None
    if name != "reset" or not arg.isdigit() or int(arg) >= N_CONFIGURATIONS:
        raise HoustonError(f"action {action!r}: CONFIG must be a configuration id 0..27, after reset only")
    return name, int(arg)


@dataclass(frozen=True)
class Drive:
    """Drive a running console from a script, as a browser would: take control, then press the
    buttons in order (reset[:CONFIG], acquire, present, position, grasp, handover, stop),
    waiting for each to finish; prints the status after each."""

    actions: tyro.conf.Positional[tuple[str, ...]]
    """buttons in order: reset[:CONFIG 0..27], acquire, present, position, grasp, handover, stop"""
    url: str = "http://127.0.0.1:8080"
    """the console's address, http://HOST:PORT"""
    timeout_s: float = 300.0
    """seconds to wait for each action to finish, > 0"""

    def __post_init__(self) -> None:
        for action in self.actions:
            _drive_action(action)
        if not self.url.startswith(("http://", "https://")):
            raise HoustonError(f"--url must be http://HOST:PORT, got {self.url!r}")
        positive("timeout-s", self.timeout_s)

    def run(self) -> None:
        from houston.server.console.driver import ConsoleDriver

        client = ConsoleDriver(self.url, timeout_s=self.timeout_s)
        try:
            client.click("Take control")
            client.wait_for_text("control: browser")
            for action in self.actions:
                name, config = _drive_action(action)
                if config is not None:
                    client.set("Configuration", config)
                client.click(DRIVE_BUTTONS[name])
                time.sleep(0.5)
                client.wait_for(
                    lambda: any(m.startswith("**idle**") for m in client.markdown()),
                    f"{action} to finish",
                    self.timeout_s,
                )
                status = next(m for m in client.markdown() if m.startswith("**"))
                print(f"{action}: " + " | ".join(line for line in status.splitlines() if line.strip()))
        finally:
            client.close()
