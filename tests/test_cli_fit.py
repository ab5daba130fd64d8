"""The fit/gof/compare/models commands, and every bad input (exit 2, one line)."""

import json
from pathlib import Path

import pytest

from activeseat.cli import main
from seatbase.shipped import dataset_path

VERTICAL = str(dataset_path("table_3_1_vertical.csv"))
GOOD_CSV = "frequency_hz,apm_mag,apm_phase_deg\n1,60,-3\n2,61,-4\n4,80,-15\n6,53,-55\n"


def run_bad(capsys, tmp_path, argv, *needles):
    out = tmp_path / "fit.json"
    code = main([*argv, "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("activeseat: error: ") and err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, err
    assert not out.exists()
    assert not list(tmp_path.glob(".*tmp"))


def write(tmp_path, name, text) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("f,apm_mag\n1,60\n2,61\n3,70\n", "'frequency_hz' is missing"),
        ("frequency_hz,apm_mag\n0,60\n2,61\n3,70\n", "non-positive frequency"),
        ("frequency_hz,apm_mag\n1,60\n1,61\n3,70\n", "repeated frequency"),
        ("frequency_hz,apm_mag\n2,60\n1,61\n3,70\n", "not sorted"),
        ("frequency_hz,apm_mag\n1,60\n2,nan\n3,70\n", "'apm_mag' has a non-numeric or missing"),
        ("frequency_hz,apm_mag\n1,60\n2,abc\n3,70\n", "'apm_mag' has a non-numeric or missing"),
        ("frequency_hz,weight\n1,60\n2,61\n3,70\n", "no fittable column"),
    ],
)
def test_bad_data_csv(capsys, tmp_path, text, problem):
    data = write(tmp_path, "data.csv", text)
    run_bad(capsys, tmp_path, ["fit", "--model", "gan2015-vertical", "--data", data],
            "data.csv: ", problem)


def test_unknown_model_name(capsys, tmp_path):
    run_bad(capsys, tmp_path, ["fit", "--model", "no-such-model", "--data", VERTICAL],
            "unknown model 'no-such-model'")


def test_toml_model_with_undefined_body(capsys, tmp_path):
    text = dataset_path("models/example-3dof-vertical.toml").read_text()
    text = text.replace('between = ["torso", "head"]', 'between = ["torso", "neck"]')
    model = write(tmp_path, "bad.toml", text)
    run_bad(capsys, tmp_path, ["fit", "--model", model, "--data", VERTICAL],
            "bad.toml: coupling 3 refers to undefined body 'neck'")


def bounds_csv(tmp_path, edit) -> str:
    rows = dataset_path("table_3_3_bounds.csv").read_text().splitlines()
    rows = [r for r in rows if r.split(",")[0] not in ("ln", "cb", "ct", "kb", "kt")]
    return write(tmp_path, "bounds.csv", "\n".join(edit(r) for r in rows) + "\n")


def test_bounds_with_lower_above_upper(capsys, tmp_path):
    path = bounds_csv(tmp_path, lambda r: r.replace("k1,120000,5000,", "k1,120000,300000,"))
    run_bad(capsys, tmp_path, ["fit", "--model", "gan2015-vertical", "--data", VERTICAL,
                               "--bounds", path], "bounds.csv: parameter 'k1' has lower bound")


def test_bounds_with_initial_outside(capsys, tmp_path):
    path = bounds_csv(tmp_path, lambda r: r.replace("k1,120000,", "k1,250000,"))
    run_bad(capsys, tmp_path, ["fit", "--model", "gan2015-vertical", "--data", VERTICAL,
                               "--bounds", path], "initial value 250000 is outside its bounds")


def test_bounds_missing_a_parameter(capsys, tmp_path):
    path = bounds_csv(tmp_path, lambda r: r)
    text = "\n".join(r for r in Path(path).read_text().splitlines() if not r.startswith("c41"))
    Path(path).write_text(text + "\n")
    run_bad(capsys, tmp_path, ["fit", "--model", "gan2015-vertical", "--data", VERTICAL,
                               "--bounds", path], "no bounds for parameter(s) c41")


def test_fit_writes_fit_json_and_plot(capsys, tmp_path):
    data = write(tmp_path, "apm.csv", GOOD_CSV)
    out, plot = tmp_path / "fit.json", tmp_path / "fit.png"
    code = main(["fit", "--model", "gan2015-vertical", "--data", data, "--starts", "1",
                 "--out", str(out), "--plot", str(plot)])
    assert code == 0, capsys.readouterr().err
    fit = json.loads(out.read_text())
    for key in ("model", "mode", "parameters", "standard_errors", "gof", "objective", "solver",
                "data"):
        assert key in fit
    assert set(fit["gof"]) == {"stht_mag", "stht_phase", "dpmi_mag", "dpmi_phase", "apm_mag",
                               "apm_phase"}
    assert fit["gof"]["stht_mag"] is None and 0 < fit["gof"]["apm_mag"] <= 1
    assert {"status", "iterations", "wall_s"} <= set(fit["solver"])
    assert len(fit["data"]["sha256"]) == 64
    assert plot.read_bytes()[:4] == b"\x89PNG"


def test_gof_json_with_table_3_4_csv_and_with_fit_json(capsys, tmp_path):
    params = str(dataset_path("table_3_4_identified.csv"))
    assert main(["gof", "--model", "gan2015-vertical", "--params", params, "--data", VERTICAL,
                 "--json"]) == 0
    table = json.loads(capsys.readouterr().out)["gof"]
    assert table["stht_mag"] == pytest.approx(0.903, abs=5e-4)
    fit = str(dataset_path("fits/gan2015-vertical-joint.json"))
    assert main(["gof", "--model", "gan2015-vertical", "--params", fit, "--data", VERTICAL]) == 0
    assert "mean GOF" in capsys.readouterr().out


def test_gof_with_params_missing_a_value(capsys, tmp_path):
    params = write(tmp_path, "p.json", json.dumps({"parameters": {"m1": 10.0}}))
    code = main(["gof", "--model", "gan2015-vertical", "--params", params, "--data", VERTICAL])
    err = capsys.readouterr().err
    assert code == 2 and "p.json: missing parameter(s)" in err and err.count("\n") == 1


def test_models_and_compare(capsys):
    assert main(["models"]) == 0
    listing = capsys.readouterr().out
    for name in ("gan2015-vertical", "gan2015-fore-and-aft", "wan-schimmels", "boileau-rakheja",
                 "stein", "qiu-griffin"):
        assert name in listing
    assert main(["compare", "--direction", "vertical", "--starts", "1", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert [r["model"] for r in rows[:3]] == ["gan2015-vertical", "wan-schimmels",
                                             "boileau-rakheja"]
    assert rows[0]["thesis"]["stht_mag"] == pytest.approx(0.908)
