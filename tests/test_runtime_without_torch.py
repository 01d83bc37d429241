"""The runtime needs no torch: only the training and export modules import torch or onnx (the
`train` extra), and every other module imports, and every method's controller builds, in a
process where torch cannot be imported."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TRAIN_EXTRA = frozenset({"torch", "onnx", "onnxscript"})
# The modules that need the train extra, and the only ones that may import them or it.
TRAINING = frozenset(
    {
        "houston.perception.segnet_torch",
        "houston.perception.onnx_export",
        "houston.perception.train_seg",
        "houston.control.grasp_net_torch",
        "houston.control.grasp_export",
        "houston.control.train_grasp",
    }
)
# The command line imports training modules inside the commands that check for the extra first;
# the speed bench imports torch inside its torch row, left out with a note without it.
LAZY_TRAINING_IMPORTERS = frozenset(
    {"houston.server.cli.train", "houston.server.bench.segmentation_speed", "houston.server.console.teaching"}
)
LAYERS = ("core", "sim", "perception", "control", "server")


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(("houston", *parts[:-1])) + ("" if parts[-1] == "__init__" else f".{parts[-1]}")


def _modules() -> dict[str, Path]:
    return {_module(p): p for layer in LAYERS for p in sorted((ROOT / layer).rglob("*.py"))}


def _imports(path: Path) -> list[tuple[int, str, bool]]:
    """(line, module, at top level) of every import in a file."""
    tree = ast.parse(path.read_text(), filename=str(path))
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.append((node.lineno, node.module, id(node) in top))
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, id(node) in top) for alias in node.names]
    return found


@pytest.mark.slow
def test_only_training_modules_import_torch_or_the_training_modules():
    bad = []
    for module, path in _modules().items():
        if module in TRAINING:
            continue
        for line, name, top in _imports(path):
            needs_extra = name.partition(".")[0] in TRAIN_EXTRA or name in TRAINING
            if needs_extra and (top or module not in LAZY_TRAINING_IMPORTERS):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {name}")
    assert bad == []


NO_TORCH = """
import sys
class NoTorch:
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {extra!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, NoTorch())
"""

CHECK = """
import importlib
for module in {modules!r}:
    importlib.import_module(module)
from houston.control.methods import METHODS, build_controller
from houston.sim.rig import sim_rig
from houston.sim.world import SimWorld
world = SimWorld()
for name in METHODS:
    build_controller(sim_rig(world), name, 0.0125)
world.close()
print("ok", len({modules!r}), len(METHODS))
"""


@pytest.mark.slow
def test_every_runtime_module_imports_and_every_method_builds_without_torch():
    modules = sorted(m for m in _modules() if m not in TRAINING)
    code = NO_TORCH.format(extra=tuple(TRAIN_EXTRA)) + CHECK.format(modules=modules)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=240, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.split()[0] == "ok"
