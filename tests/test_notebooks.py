"""The notebooks in ``notebooks/``: each one runs top to bottom in quick mode, and is stored clean.

Every ``notebooks/*.ipynb`` is picked up automatically. The execution test runs each notebook with
``SEBIC_QUICK=1`` in a fresh kernel started from *this* interpreter (``sys.executable``, the venv's
python): the kernelspec is written to a temporary folder and used through its own
``KernelSpecManager``, so no user or system-wide Jupyter kernel can be picked up instead. An extra
cell appended to the in-memory copy checks the kernel's ``sys.executable`` and ``sys.prefix``.

Select with ``pytest -m notebooks``; deselect with ``-m "not notebooks"``.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time
from pathlib import Path

import nbformat
import pytest
from jupyter_client.kernelspec import KernelSpecManager
from jupyter_client.manager import AsyncKernelManager
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

NOTEBOOK_DIR = Path(__file__).resolve().parents[1] / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
#: Per-cell timeout (s): quick mode is meant to finish a whole notebook in well under a minute.
CELL_TIMEOUT = 300
#: A whole notebook in quick mode (s): the target is < 60 s; this only catches gross regressions.
QUICK_BUDGET = 180
KERNEL_NAME = "sebic-test-python"
PROBE = "import sys; print(repr((sys.executable, sys.prefix)))"


def _ids(paths: list[Path]) -> list[str]:
    return [p.name for p in paths]


def test_there_are_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


def _kernel_manager(tmp: Path) -> AsyncKernelManager:
    """A kernel manager whose only kernelspec runs ipykernel with this interpreter."""
    spec_dir = tmp / "kernels" / KERNEL_NAME
    spec_dir.mkdir(parents=True)
    spec = {
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "sebic test (venv python)",
        "language": "python",
    }
    (spec_dir / "kernel.json").write_text(json.dumps(spec))
    ksm = KernelSpecManager(kernel_dirs=[str(tmp / "kernels")], ensure_native_kernel=False)
    return AsyncKernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=ksm)


@pytest.mark.notebooks
@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_runs_in_quick_mode(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setenv("SEBIC_QUICK", "1")
    # A fresh IPython profile in tmp: no user config (startup scripts, history) leaks in.
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    nb = nbformat.read(path, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell(PROBE))
    work = tmp_path / "cwd"
    work.mkdir()
    km = _kernel_manager(tmp_path)
    client = NotebookClient(
        nb,
        km=km,
        timeout=CELL_TIMEOUT,
        allow_errors=False,
        resources={"metadata": {"path": str(work)}},
    )
    t = time.perf_counter()
    try:
        client.execute(cleanup_kc=True)  # shut the kernel down afterwards (nbclient does not own km)
    except CellExecutionError as exc:  # the message holds the cell's source and traceback
        pytest.fail(f"{path.name} failed in quick mode:\n{exc}", pytrace=False)
    finally:
        if km.has_kernel:
            asyncio.run(km.shutdown_kernel(now=True))
    elapsed = time.perf_counter() - t
    print(f"{path.name}: {elapsed:.1f} s in quick mode")
    assert elapsed < QUICK_BUDGET, f"{path.name} took {elapsed:.0f} s in quick mode (target < 60 s)"
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.output_type == "error"]
    assert not errors, errors
    probe = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.output_type == "stream").strip()
    assert probe == repr((sys.executable, sys.prefix)), f"the kernel is not this interpreter: {probe}"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_is_stored_without_outputs(path: Path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    dirty = [
        i
        for i, c in enumerate(nb.cells)
        if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)
    ]
    assert not dirty, f"{path.name}: cells {dirty} have outputs or execution counts; clear them before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=_ids(NOTEBOOKS))
def test_notebook_first_code_cell_reads_quick_mode(path: Path):
    nb = nbformat.read(path, as_version=4)
    first = next((c for c in nb.cells if c.cell_type == "code"), None)
    assert first is not None, f"{path.name} has no code cell"
    assert "SEBIC_QUICK" in first.source, f"{path.name}: the first code cell must set QUICK from SEBIC_QUICK"
