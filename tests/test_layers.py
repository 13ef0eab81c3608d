"""The layers of pyproject.toml's [tool.importlinter] hold on the tree, and `lint-imports` catches
an import that runs up them (planted in a copy of the tree, never in the tree itself)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "pyproject.toml"


def lint_imports(where: Path) -> subprocess.CompletedProcess:
    """`lint-imports` with the project's contracts over the paperviz/ and webapp/ found in where."""
    return subprocess.run([str(Path(sys.executable).parent / "lint-imports"), "--no-cache", str(CONFIG)], cwd=where,
                          env={**os.environ, "PYTHONPATH": str(where)}, capture_output=True, text=True, timeout=120)


def test_the_tree_keeps_its_layers():
    out = lint_imports(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.parametrize("module, planted, named", [
    ("paperviz/paper/__init__.py", "import paperviz.cli", "paperviz.paper -> paperviz.cli"),  # the bottom imports the top
    ("paperviz/log/__init__.py", "import paperviz.sim", "paperviz.log -> paperviz.sim"),  # siblings kept apart
    ("webapp/live/session.py", "import webapp.live.hub", "webapp.live.session -> webapp.live.hub"),
    # a cycle inside one package (config is imported by trial): the cycles contract names it
    ("paperviz/sim/config.py", "import paperviz.sim.trial", "No cycles are allowed in paperviz.sim"),
])
def test_an_import_up_the_layers_fails_naming_it(tmp_path, module, planted, named):
    for package in ("paperviz", "webapp"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("__pycache__", "static"))
    with open(tmp_path / module, "a") as f:
        f.write(f"\n{planted}  # planted by tests/test_layers.py\n")
    out = lint_imports(tmp_path)
    assert out.returncode != 0 and named in out.stdout, out.stdout + out.stderr
