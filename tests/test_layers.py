"""The import contract (pyproject.toml, ``[tool.importlinter]``) holds, and breaks on an upward import."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).with_name("lint-imports")

pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed")


def lint(package_parent: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(package_parent)}
    return subprocess.run(
        [str(LINT), "--config", str(ROOT / "pyproject.toml"), "--no-cache"],
        capture_output=True,
        text=True,
        env=env,
        cwd=package_parent,
        timeout=300,
    )


def copy_package(tmp_path: Path) -> Path:
    shutil.copytree(ROOT / "sebic", tmp_path / "sebic", ignore=shutil.ignore_patterns("__pycache__", "data"))
    (tmp_path / "sebic" / "data").mkdir()
    (tmp_path / "sebic" / "data" / "__init__.py").write_text("")
    return tmp_path


def test_the_contract_is_kept() -> None:
    res = lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "4 kept, 0 broken" in res.stdout


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        ("model/ground.py", "import sebic.optim.floquet", "Layers"),
        ("control/episode.py", "from sebic.rl import env", "Layers"),
        ("optim/floquet.py", "import torch", "No learning machinery"),
        ("parallel.py", "import sebic.model.validation", "stand alone"),
        ("outputs.py", "import sebic.model.validation", "stand alone"),
    ],
)
def test_an_upward_import_breaks_it(tmp_path: Path, module: str, line: str, contract: str) -> None:
    parent = copy_package(tmp_path)
    target = parent / "sebic" / module
    target.write_text(target.read_text() + f"\n{line}  # deliberately upward\n")
    res = lint(parent)
    assert res.returncode != 0
    broken = [row for row in res.stdout.splitlines() if row.endswith("BROKEN")]
    assert any(contract in row for row in broken), res.stdout
