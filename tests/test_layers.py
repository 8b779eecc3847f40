"""The import contracts of pyproject.toml ([tool.importlinter]): the layers, top to bottom, and no
circle of imports inside a package. Checked on the package as it is, and on copies of it with an
upward import or a circle put in, which the contracts must refuse."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import adrcarm

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = Path(adrcarm.__file__).resolve().parent

pytest.importorskip("importlinter")


def _lint(src: Path, config: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(src)}
    lint = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; "
            "sys.argv[0] = 'lint-imports'; lint_imports_command()"]
    return subprocess.run([*lint, str(config), "--no-cache"], capture_output=True, text=True,
                          env=env, cwd=src, timeout=120)


def test_the_package_keeps_its_layers_and_has_no_circle():
    out = _lint(PACKAGE.parent, ROOT / "pyproject.toml")
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert "2 kept, 0 broken" in out.stdout


@pytest.fixture
def copy(tmp_path):
    """A copy of the package and of pyproject.toml, to break on purpose."""
    shutil.copytree(PACKAGE, tmp_path / "adrcarm", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def _append(path: Path, line: str) -> None:
    path.write_text(path.read_text() + f"\n{line}\n")


def test_an_upward_import_breaks_the_layers(copy):
    _append(copy / "adrcarm" / "sim" / "engine.py", "from ..control import adrc  # noqa")
    out = _lint(copy, copy / "pyproject.toml")
    assert out.returncode != 0
    assert "adrcarm.sim is not allowed to import adrcarm.control" in out.stdout


def test_a_circle_inside_a_package_is_refused(copy):
    _append(copy / "adrcarm" / "scenario" / "robots.py", "from . import spec  # noqa")
    out = _lint(copy, copy / "pyproject.toml")
    assert out.returncode != 0
    assert "No cycles are allowed in adrcarm.scenario" in out.stdout
