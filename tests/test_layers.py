"""The import rule (docs/conventions.md, "Rooms and the import rule"): core imports nothing of
ours; sim and perception import core; control imports core and perception; server imports
anything. Inside server, by room: console and eval may import recordings, bus and datasets, not
each other; bench and cli import anything; nothing imports bench or cli (but cli imports bench).
`web_assets` is a data-only package (files the console serves): no code, and only server uses it."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ALLOWED: dict[str, frozenset[str]] = {
    "core": frozenset({"core"}),
    "sim": frozenset({"core", "sim"}),
    "perception": frozenset({"core", "perception"}),
    "control": frozenset({"core", "perception", "control"}),
    "server": frozenset({"core", "sim", "perception", "control", "server", "web_assets"}),
}
# The rooms of server/ and what each may import of server (a room always its own); the modules
# at server/'s top (SHARED) are for every room and import no room.
SERVER_ROOMS: dict[str, frozenset[str]] = {
    "bus": frozenset(),
    "recordings": frozenset({"bus"}),
    "datasets": frozenset({"bus", "recordings"}),
    "console": frozenset({"bus", "recordings", "datasets"}),
    "eval": frozenset({"bus", "recordings", "datasets"}),
    "bench": frozenset({"bus", "recordings", "datasets", "console", "eval"}),
    "cli": frozenset({"bus", "recordings", "datasets", "console", "eval", "bench"}),
}
SHARED = frozenset({"data_dir", "stats"})
DATA_PACKAGES: dict[str, frozenset[str]] = {"web_assets": frozenset({"server"})}  # -> who may use it


def houston_imports(path: Path) -> list[tuple[int, str]]:
    """(line, imported module) of every `houston.*` import in a file, lazy ones included."""
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found += [(node.lineno, name) for name in names if name == "houston" or name.startswith("houston.")]
    return found


def violations(layer: str) -> list[str]:
    bad = []
    for path in sorted((ROOT / layer).rglob("*.py")):
        for line, module in houston_imports(path):
            parts = module.split(".")
            target = parts[1] if len(parts) > 1 else ""
            if target not in ALLOWED[layer]:
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    return bad


def room_of(path: Path, server: Path) -> str:
    """The room of a file under `server` (`server/eval/plan.py`: eval; `server/stats.py`: stats)."""
    parts = path.relative_to(server).parts
    return parts[0] if len(parts) > 1 else Path(parts[0]).stem


def room_violations(server: Path = ROOT / "server") -> list[str]:
    """Imports between server's rooms that the rule forbids, one line each."""
    bad = []
    for path in sorted(server.rglob("*.py")):
        room = room_of(path, server)
        if room == "__init__":
            continue
        for line, module in houston_imports(path):
            parts = module.split(".")
            if parts[1:2] != ["server"] or len(parts) < 3:
                continue
            target = parts[2]
            if target == room or (target in SHARED and room not in SHARED):
                continue
            if target not in SERVER_ROOMS.get(room, frozenset()):
                bad.append(f"{path.relative_to(server.parent)}:{line} ({room}) imports {module}")
    return bad


def test_server_rooms_import_by_the_rule() -> None:
    assert room_violations() == []


def test_every_server_folder_is_a_room() -> None:
    rooms = {p.parent.name for p in (ROOT / "server").glob("*/__init__.py")}
    shared = {p.stem for p in (ROOT / "server").glob("*.py")} - {"__init__"}
    assert rooms == set(SERVER_ROOMS) and shared == SHARED


def test_the_room_rule_sees_console_importing_eval(tmp_path: Path) -> None:
    (tmp_path / "server" / "console").mkdir(parents=True)
    (tmp_path / "server" / "console" / "x.py").write_text("from houston.server.eval.plan import plan\n")
    assert room_violations(tmp_path / "server") == [
        "server/console/x.py:1 (console) imports houston.server.eval.plan"
    ]


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_imports_only_go_down(layer: str) -> None:
    assert violations(layer) == []


def test_the_rule_sees_a_sideways_import(tmp_path: Path) -> None:
    sample = tmp_path / "x.py"
    sample.write_text("def f():\n    from houston.sim.world import SimWorld\n")
    assert houston_imports(sample) == [(2, "houston.sim.world")]


def test_every_package_folder_is_a_layer() -> None:
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"tests"}
    assert packages == set(ALLOWED) | set(DATA_PACKAGES)


@pytest.mark.parametrize("package", sorted(DATA_PACKAGES))
def test_a_data_package_holds_no_code(package: str) -> None:
    assert [p.name for p in (ROOT / package).rglob("*.py")] == ["__init__.py"]
    body = ast.parse((ROOT / package / "__init__.py").read_text()).body
    assert len(body) <= 1 and all(isinstance(n, ast.Expr) and isinstance(n.value, ast.Constant) for n in body)


@pytest.mark.parametrize("package", sorted(DATA_PACKAGES))
def test_only_its_users_name_a_data_package(package: str) -> None:
    """Neither an import nor an importlib.resources name (`files("houston.web_assets")`)."""
    others = set(ALLOWED) - DATA_PACKAGES[package]
    named = [
        str(p.relative_to(ROOT))
        for layer in sorted(others)
        for p in sorted((ROOT / layer).rglob("*.py"))
        if f"houston.{package}" in p.read_text()
    ]
    assert named == []
