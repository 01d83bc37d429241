"""Every code name the README and docs/ cite (`houston.control.handover_config.VerifyConfig`,
`houston.server.bus.connection.STALE_AFTER_S`, ...) exists: the longest leading part that is a
module of this package is a file here, the next part a name its top level defines (not one it
only imports: the docs cite where a thing is made; a package's `__init__` may re-export), and a
part after a class a name the class's body binds. Parsed with ast, nothing is imported; a split
module leaves no reader at the old place."""

from __future__ import annotations

import ast
import re
from functools import cache
from pathlib import Path

import pytest

from tests.test_public_api import ROOT, bound_names, module_path

REFERENCE = re.compile(r"`(houston(?:\.[A-Za-z_][A-Za-z_0-9]*)+)")
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])


def cited(path: Path) -> set[str]:
    """The dotted `houston.*` names a Markdown file cites in code spans."""
    return set(REFERENCE.findall(path.read_text()))


@cache
def tree_of(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def imported_names(body: list[ast.stmt]) -> set[str]:
    """Names a module's top level binds by importing them."""
    return {
        (alias.asname or alias.name).split(".")[0]
        for node in body
        if isinstance(node, (ast.Import, ast.ImportFrom))
        for alias in node.names
    }


def defined_names(path: Path) -> set[str]:
    """Names a module defines at its top level; a package's `__init__` counts its imports too."""
    body = tree_of(path).body
    names = bound_names(body)
    return names if path.name == "__init__.py" else names - imported_names(body)


def class_names(node: ast.ClassDef) -> set[str]:
    """Names a class body binds: methods, fields, class attributes."""
    return bound_names(node.body)


def missing_part(reference: str) -> str | None:
    """`reference` up to its first part that does not exist, None when it all does."""
    parts = reference.split(".")
    for end in range(len(parts), 1, -1):
        path = module_path(".".join(parts[:end]))
        if path is not None:
            break
    else:
        return ".".join(parts[:2])
    rest = parts[end:]
    if not rest:
        return None
    tree = tree_of(path)
    if rest[0] not in defined_names(path):
        return ".".join(parts[: end + 1])
    if len(rest) > 1:
        classes = [n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == rest[0]]
        if classes and rest[1] not in class_names(classes[0]):
            return ".".join(parts[: end + 2])
    return None


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_cited_name_exists(doc: Path) -> None:
    wrong = {ref: part for ref in sorted(cited(doc)) if (part := missing_part(ref)) is not None}
    assert not wrong, f"{doc.relative_to(ROOT)} cites names that do not exist: {wrong}"


def test_the_check_finds_a_name_that_does_not_exist() -> None:
    assert missing_part("houston.control.handover_config.VerifyConfig") is None
    assert missing_part("houston.control.handover_config.VerifyConfig.max_closes") is None
    wrong_module = "houston.control.handover.VerifyConfig"
    assert missing_part(wrong_module) == wrong_module
    wrong_field = "houston.control.handover_config.VerifyConfig.no_such_field"
    assert missing_part(wrong_field) == wrong_field
    assert missing_part("houston.server.bus.client.STALE_AFTER_S") == "houston.server.bus.client"
