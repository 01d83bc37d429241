"""Each server module that another module of the package imports from shows its face: an
`__all__`, which names everything the package's other modules take from it."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(("houston", *(parts[:-1] if parts[-1] == "__init__" else parts)))


def _modules() -> dict[str, Path]:
    layers = ("core", "sim", "perception", "control", "server")
    return {_module_name(p): p for layer in layers for p in (ROOT / layer).rglob("*.py")}


def _exports(path: Path) -> set[str] | None:
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            return set(ast.literal_eval(node.value))
    return None


def test_server_modules_others_import_have_an_all_naming_what_they_take() -> None:
    modules = _modules()
    taken: dict[str, set[str]] = {}
    for name, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("houston.server"):
                if node.module != name and node.module in modules:
                    taken.setdefault(node.module, set()).update(a.name for a in node.names)
    problems = []
    for module, names in sorted(taken.items()):
        names -= {n for n in names if f"{module}.{n}" in modules}  # submodules of a package
        if not names:
            continue
        exports = _exports(modules[module])
        if exports is None:
            problems.append(f"{module}: no __all__ (others import {sorted(names)})")
        elif missing := names - exports:
            problems.append(f"{module}: __all__ lacks {sorted(missing)}")
    assert problems == []
