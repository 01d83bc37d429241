"""The package passes mypy (basic mode, configured in pyproject.toml's [tool.mypy])."""

import importlib.util
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# The folders that setuptools maps to houston.<name>: core, sim, perception, control, server, ...
PACKAGE_DIR = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-dir"]


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is in the test extra")
def test_mypy(tmp_path):
    # mypy cannot follow the editable install's import hook, so it checks a link tree laid
    # out as the installed package: houston/core -> <repo>/core, and so on.
    package = tmp_path / "houston"
    package.mkdir()
    for name, folder in PACKAGE_DIR.items():
        (package / name.removeprefix("houston.")).symlink_to(ROOT / folder, target_is_directory=True)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "houston",
            "--explicit-package-bases",
            "--namespace-packages",
            "--config-file",
            str(ROOT / "pyproject.toml"),
            "--cache-dir",
            str(tmp_path / ".mypy_cache"),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
