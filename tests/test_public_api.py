"""The public face of each layer: a module of core, sim, perception or control that defines `__all__`
lists only names it has, and every module of another top-level folder (server included; tests are
free to reach inside) imports from it only names in that `__all__`. Parsed with ast, nothing is
imported; a module without `__all__` is not checked."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core", "sim", "perception", "control")
IMPORTERS = (*LAYERS, "server")


def module_path(module: str) -> Path | None:
    """The file of a `houston.*` module (`houston.sim.raycast.scene`: sim/raycast/scene.py), or None."""
    parts = module.split(".")[1:]
    if not parts:
        return None
    base = ROOT.joinpath(*parts)
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def bound_names(body: list[ast.stmt]) -> set[str]:
    """Names a module's top level binds: definitions, assignments and imports, those under a
    top-level `if` or `try` (TYPE_CHECKING, optional imports) included."""
    names: set[str] = set()
    for node in body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(alias.asname or alias.name).split(".")[0] for alias in node.names}
        elif isinstance(node, ast.If):
            names |= bound_names(node.body) | bound_names(node.orelse)
        elif isinstance(node, ast.Try):
            names |= bound_names(node.body) | bound_names(node.orelse) | bound_names(node.finalbody)
            for handler in node.handlers:
                names |= bound_names(handler.body)
    return names


def dunder_all(tree: ast.Module) -> list[str] | None:
    """The strings of a module's top-level `__all__ = [...]` (or tuple), None where it has none."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            assert isinstance(node.value, (ast.List, ast.Tuple)), "__all__ must be a literal list"
            return [ast.literal_eval(element) for element in node.value.elts]
    return None


def parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def declaring_modules() -> list[Path]:
    """The files of core, sim, perception and control that define `__all__`."""
    paths = sorted(path for layer in LAYERS for path in (ROOT / layer).rglob("*.py"))
    return [path for path in paths if dunder_all(parse(path)) is not None]


def public_names(module: str) -> list[str] | None:
    """`__all__` of a layer module, None where the module has none (or is not a layer's)."""
    path = module_path(module)
    if path is None or module.split(".")[1] not in LAYERS:
        return None
    return dunder_all(parse(path))


def test_the_layers_declare_their_public_names():
    assert len(declaring_modules()) >= 70


@pytest.mark.parametrize("path", declaring_modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_all_names_exist(path: Path):
    tree = parse(path)
    names = dunder_all(tree) or []
    assert len(names) == len(set(names)), f"duplicates in __all__: {names}"
    missing = sorted(set(names) - bound_names(tree.body))
    assert not missing, f"{path.relative_to(ROOT)}: __all__ names what it does not define: {missing}"


def foreign_imports(path: Path) -> list[tuple[int, str, str]]:
    """(line, module, name) of every `from houston.X... import name` in a file whose X is not the
    file's own top-level folder, lazy imports included."""
    own = path.relative_to(ROOT).parts[0]
    found = []
    for node in ast.walk(parse(path)):
        if not (isinstance(node, ast.ImportFrom) and node.module and node.level == 0):
            continue
        parts = node.module.split(".")
        if parts[0] != "houston" or len(parts) < 2 or parts[1] == own:
            continue
        found += [(node.lineno, node.module, alias.name) for alias in node.names]
    return found


def test_imports_across_folders_use_public_names():
    bad = []
    for path in sorted(p for top in IMPORTERS for p in (ROOT / top).rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        for line, module, name in foreign_imports(path):
            names = public_names(module)
            if names is None or name in names or module_path(f"{module}.{name}") is not None:
                continue
            bad.append(f"{rel}:{line} imports {name} from {module}, which is not in its __all__")
    assert not bad, "\n".join(bad)


def test_checker_parts():
    """The checker's parts on a made-up module: a name `__all__` lists but the module lacks is seen."""
    tree = ast.parse("import os\nfrom x import y as z\nif True:\n    W = 1\n__all__ = ['V', 'W', 'z']\n")
    assert dunder_all(tree) == ["V", "W", "z"]
    assert set(dunder_all(tree) or ()) - bound_names(tree.body) == {"V"}
    assert "R_to_rpy" in (public_names("houston.core.transforms") or ())
    assert public_names("houston.server.stats") is None
