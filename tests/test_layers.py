"""The import rule: core imports nothing of ours; sim and perception import core; control
imports core and perception; server imports anything (DESIGN.md, docs/conventions.md).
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
