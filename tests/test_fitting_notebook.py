"""notebooks/gof_comparison.ipynb runs top to bottom (outputs are not committed)."""

from pathlib import Path

import nbformat
from nbclient import NotebookClient

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "gof_comparison.ipynb"


def test_gof_comparison_notebook_executes():
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not cell.get("outputs") for cell in notebook.cells if cell.cell_type == "code")
    NotebookClient(notebook, timeout=120, kernel_name="python3").execute()
    text = notebook.cells[-1].outputs[0]["text"]
    assert "vertical mean GOF: thesis 84.6 %" in text
