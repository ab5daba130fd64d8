"""notebooks/gof_comparison.ipynb runs top to bottom (outputs are not committed)."""


def test_gof_comparison_notebook_executes(execute_notebook):
    notebook = execute_notebook("gof_comparison.ipynb")
    text = notebook.cells[-1].outputs[0]["text"]
    assert "vertical mean GOF: thesis 84.6 %" in text
