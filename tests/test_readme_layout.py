"""The README's layout table (under "For developers") names every package folder, and only folders that
are there."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("core", "sim", "perception", "control", "server", "web_assets")
SECTION = "## For developers"
ROW = re.compile(r"^\| `(?P<folder>[\w/]+)/` \| (?P<what>.*) \|$", re.M)


def table_rows(readme: str) -> dict[str, str]:
    """Folder -> its description, from the table under the README's SECTION."""
    section = readme.split(SECTION, 1)[1].split("\n## ", 1)[0]
    return {m["folder"]: m["what"] for m in ROW.finditer(section)}


def package_folders() -> set[str]:
    return {
        str(init.parent.relative_to(ROOT)) for layer in LAYERS for init in (ROOT / layer).rglob("__init__.py")
    }


def test_the_table_names_every_package_folder_and_no_other() -> None:
    rows = set(table_rows((ROOT / "README.md").read_text()))
    assert package_folders() - rows == set()
    assert {row for row in rows if not (ROOT / row).is_dir()} == set()


def test_the_parser_reads_a_row() -> None:
    text = f"{SECTION}\n\n| folder | what |\n|---|---|\n| `sim/raycast/` | the ray caster |\n\n## Next\n"
    assert table_rows(text) == {"sim/raycast": "the ray caster"}


def test_pyproject_packages_every_package_folder() -> None:
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    folders = {"houston." + folder.replace("/", ".") for folder in package_folders()}
    assert folders - listed == set(), "a wheel would leave these out"
