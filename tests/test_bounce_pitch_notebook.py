"""notebooks/bounce_pitch.ipynb runs top to bottom and its numbers hold."""

import json


def test_bounce_pitch_notebook_executes(execute_notebook, tmp_path):
    results = tmp_path / "results.json"
    notebook = execute_notebook("bounce_pitch.ipynb", timeout_s=300,
                                env={"ACTIVESEAT_NOTEBOOK_RESULTS": str(results)})
    errors = [out for cell in notebook.cells if cell.cell_type == "code"
              for out in cell.outputs if out.output_type == "error"]
    assert not errors
    runs = json.loads(results.read_text())
    assert set(runs) == {"fxlms-mc", "fxlms-mc-online", "lqg-mc", "fxlms"}
    for f in ("6", "12"):
        assert runs["fxlms-mc"]["attenuation_db"]["seat_pan_pitch"][f] >= 20.0
        assert abs(runs["fxlms"]["attenuation_db"]["seat_pan_pitch"][f]) <= 3.0
    assert runs["fxlms"]["ganged"] and not runs["fxlms-mc"]["ganged"]
    assert all(r["electrical_power_mean_w"] > 10.0 for r in runs.values())
