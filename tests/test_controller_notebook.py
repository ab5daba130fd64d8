"""notebooks/controller_benchmark.ipynb runs top to bottom and its numbers hold."""

import json


def test_controller_benchmark_notebook_executes(execute_notebook, tmp_path):
    results = tmp_path / "results.json"
    notebook = execute_notebook("controller_benchmark.ipynb",
                                env={"ACTIVESEAT_NOTEBOOK_RESULTS": str(results)})
    errors = [out for cell in notebook.cells if cell.cell_type == "code"
              for out in cell.outputs if out.output_type == "error"]
    assert not errors
    data = json.loads(results.read_text())
    rows = {(r["scenario"], r["controller"]): r for r in data["table"]}
    assert set(rows) == {(s, c) for s in ("rig-single-6hz-sp1", "rig-harmonics-4-6-8-12",
                                          "rig-mass-change", "rig-lowfreq-1hz")
                         for c in ("fxlms", "fxlms-online", "lqg", "ffpi")}
    assert rows["rig-single-6hz-sp1", "fxlms"]["error sensor (dB)"] >= 30.0
    exported = data["exported_fxlms"]
    assert exported["attenuation_db"]["seat_pan"]["6"] >= 30.0
    assert exported["watchdog_events"] == 0
    assert data["fit_percent"]["S"] > 90.0
