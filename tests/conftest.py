"""Shared test helpers."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


@pytest.fixture
def execute_notebook(monkeypatch, tmp_path):
    """Return ``run(name, timeout_s=120, env=None) -> executed notebook``.

    The notebook must be committed without outputs; it runs top to bottom in a fresh kernel
    with matplotlib on Agg, its working directory ``tmp_path`` and ``env`` added to the
    kernel's environment.
    """

    def run(name: str, timeout_s: int = 120, env: dict | None = None):
        notebook = nbformat.read(NOTEBOOKS / name, as_version=4)
        committed = [i for i, cell in enumerate(notebook.cells)
                     if cell.cell_type == "code" and cell.get("outputs")]
        assert not committed, f"{name}: outputs committed in code cells {committed}"
        monkeypatch.setenv("MPLBACKEND", "Agg")
        for key, value in (env or {}).items():
            monkeypatch.setenv(key, value)
        NotebookClient(notebook, timeout=timeout_s, kernel_name="python3",
                       resources={"metadata": {"path": str(tmp_path)}}).execute()
        return notebook

    return run
