"""The import rule (docs/conventions.md, "Rooms and the import rule"): core imports nothing of
ours; sim and perception import core; control imports core and perception; server imports
anything. Inside server, by room: console and eval may import recordings, bus and datasets, not
each other; bench and cli import anything; nothing imports bench or cli (but cli imports bench).
`web_assets` is a data-only package (files the console serves): no code, and only server uses it.

An import counts wherever it stands: at a module's top, inside a function or a class, under
`if TYPE_CHECKING:`. One imported lazily for startup speed (torch, a heavy module a CLI command
needs) is fine, as long as it keeps these rules; and the modules of `houston`, counting every such
import, import one another in no cycle."""

from __future__ import annotations

import ast
from collections import deque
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


def module_name(path: Path, root: Path = ROOT) -> str:
    """The module that a file under `root` is: `houston.sim.world` for root/sim/world.py, a
    package's own name for its `__init__.py`."""
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(("houston", *(parts[:-1] if parts[-1] == "__init__" else parts)))


def is_module(name: str, root: Path = ROOT) -> bool:
    """Whether `houston.a.b` is a module or a package of the tree at `root`."""
    folder = root.joinpath(*name.split(".")[1:])
    return name.startswith("houston.") and (
        folder.with_suffix(".py").is_file() or (folder / "__init__.py").is_file()
    )


def _absolute(node: ast.ImportFrom, path: Path, root: Path) -> str:
    """The module a `from ... import` names, a relative one read from the file's place under `root`."""
    if node.level == 0:
        return node.module or ""
    package = module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    base = package[: len(package) - (node.level - 1)]
    return ".".join([*base, node.module] if node.module else base)


def houston_imports(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, imported module) of every `houston.*` import in a file, sorted, wherever it stands
    (the top level, a function, a class, `if TYPE_CHECKING:`): `from M import N` names M.N where
    that is a module of `root`'s tree, else M; a relative import names the absolute module."""
    found: set[tuple[int, str]] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.ImportFrom):
            module = _absolute(node, path, root)
            names = [
                f"{module}.{alias.name}" if is_module(f"{module}.{alias.name}", root) else module
                for alias in node.names
            ]
        elif isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        else:
            continue
        found |= {(node.lineno, name) for name in names if name == "houston" or name.startswith("houston.")}
    return sorted(found)


def violations(layer: str, root: Path = ROOT) -> list[str]:
    """Imports of a layer's files (under `root`) that the rule forbids, one line each."""
    bad = []
    for path in sorted((root / layer).rglob("*.py")):
        for line, module in houston_imports(path, root):
            parts = module.split(".")
            target = parts[1] if len(parts) > 1 else ""
            if target not in ALLOWED[layer]:
                bad.append(f"{path.relative_to(root)}:{line} imports {module}")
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
        for line, module in houston_imports(path, server.parent):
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


@pytest.mark.parametrize(
    "source",
    ["from houston.server.eval.plan import plan\n", "def f():\n    from houston.server.eval import plan\n"],
    ids=["top", "in a function"],
)
def test_the_room_rule_sees_console_importing_eval(tmp_path: Path, source: str) -> None:
    (tmp_path / "server" / "eval").mkdir(parents=True)
    (tmp_path / "server" / "eval" / "plan.py").write_text('"""Plans."""\n')
    (tmp_path / "server" / "console").mkdir(parents=True)
    (tmp_path / "server" / "console" / "x.py").write_text(source)
    line = source.count("\n")
    assert room_violations(tmp_path / "server") == [
        f"server/console/x.py:{line} (console) imports houston.server.eval.plan"
    ]


@pytest.mark.parametrize("layer", sorted(ALLOWED))
def test_imports_only_go_down(layer: str) -> None:
    assert violations(layer) == []


def test_the_rule_sees_a_sideways_import(tmp_path: Path) -> None:
    sample = tmp_path / "x.py"
    sample.write_text("def f():\n    from houston.sim.world import SimWorld\n")
    assert houston_imports(sample) == [(2, "houston.sim.world")]


def test_the_rule_sees_imports_wherever_they_stand(tmp_path: Path) -> None:
    (tmp_path / "core").mkdir()
    (tmp_path / "core" / "x.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from houston.sim.world import SimWorld\n"
        "class A:\n"
        "    def f(self):\n"
        "        import houston.perception.segnet\n"
        "def g():\n"
        "    from ..control import grasp_net\n"
    )
    assert violations("core", tmp_path) == [
        "core/x.py:3 imports houston.sim.world",
        "core/x.py:6 imports houston.perception.segnet",
        "core/x.py:8 imports houston.control",
    ]


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Each module of the `houston` tree at `root` -> the modules of it that it imports, wherever
    the import stands (its own name left out)."""
    paths = {
        module_name(path, root): path
        for package in sorted({*ALLOWED, *DATA_PACKAGES})
        for path in sorted((root / package).rglob("*.py"))
    }
    return {
        name: {module for _, module in houston_imports(path, root) if module in paths and module != name}
        for name, path in paths.items()
    }


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    """The modules that `start` imports, directly or through others (itself if it is on a cycle)."""
    seen: set[str] = set()
    todo = list(graph[start])
    while todo:
        module = todo.pop()
        if module not in seen:
            seen.add(module)
            todo += graph[module]
    return seen


def _shortest_cycle(graph: dict[str, set[str]], start: str) -> list[str]:
    """A shortest import cycle through `start`: its modules in import order, `start` first and last."""
    parent: dict[str, str] = {}
    queue = deque([start])
    while queue:
        module = queue.popleft()
        for imported in sorted(graph[module]):
            if imported == start:
                path = [module]
                while path[-1] != start:
                    path.append(parent[path[-1]])
                return [*reversed(path), start]
            if imported not in parent:
                parent[imported] = module
                queue.append(imported)
    return []


def import_cycles(root: Path = ROOT) -> list[list[str]]:
    """One shortest cycle for each knot of the import graph (modules each of which imports every
    other, at last), through the knot's first module by name."""
    graph = import_graph(root)
    reach = {module: _reachable(graph, module) for module in graph}
    cycles: list[list[str]] = []
    knotted: set[str] = set()
    for module in sorted(graph):
        if module in reach[module] and module not in knotted:
            knotted |= {other for other in reach[module] if module in reach[other]}
            cycles.append(_shortest_cycle(graph, module))
    return cycles


def test_the_modules_import_one_another_in_no_cycle() -> None:
    cycles = import_cycles()
    assert cycles == [], "import cycles:\n" + "\n".join(" -> ".join(cycle) for cycle in cycles)


def test_the_cycle_check_sees_a_cycle_through_a_lazy_import(tmp_path: Path) -> None:
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "__init__.py").write_text('"""The package."""\n')
    (tmp_path / "sim" / "a.py").write_text("from houston.sim.b import g\n")
    (tmp_path / "sim" / "b.py").write_text("from houston.sim.c import h\n\ndef g():\n    pass\n")
    (tmp_path / "sim" / "c.py").write_text("def h():\n    from houston.sim import a\n")
    (tmp_path / "sim" / "d.py").write_text("from houston.sim.a import g\n")  # into the cycle, not on it
    assert import_cycles(tmp_path) == [["houston.sim.a", "houston.sim.b", "houston.sim.c", "houston.sim.a"]]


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
