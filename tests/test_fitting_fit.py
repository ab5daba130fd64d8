"""CasADi fits: recovery of known parameters, the judged GOF targets, golden regression."""

import json
from pathlib import Path

import numpy as np
import pytest

from fitting.compare import target_data
from fitting.data import GOF_KEYS, ResponseData
from fitting.fit import fit_model, start_points
from fitting.gof import reference_gof
from fitting.model_response import frequency_response
from fitting.models import load_model
from seatbase.shipped import dataset_path

GOLDEN = Path(__file__).parent / "golden" / "gan2015_vertical_joint_mean.json"
EXAMPLE = dataset_path("models/example-3dof-vertical.toml")
TRUE_3DOF = {
    "m1": 18.0, "m2": 30.0, "m3": 5.0, "k1": 80000.0, "c1": 2000.0,
    "k2": 40000.0, "c2": 700.0, "k3": 150000.0, "c3": 400.0,
}


def synthetic(spec, parameters, keys=GOF_KEYS) -> ResponseData:
    f = np.linspace(0.5, 20.0, 25)
    r = frequency_response(spec, parameters, f)
    curves = {}
    for key in keys:
        function, part = key.split("_")
        h = r[function]
        curves[key] = np.abs(h) if part == "mag" else np.degrees(np.unwrap(np.angle(h)))
    return ResponseData(path="synthetic", frequency_hz=f, curves=curves)


def test_recovers_known_parameters_from_synthetic_data():
    spec = load_model(EXAMPLE)
    result = fit_model(spec, synthetic(spec, TRUE_3DOF), starts=3, seed=1)
    assert result.mean_gof > 0.9999
    for name, value in TRUE_3DOF.items():
        assert result.parameters[name] == pytest.approx(value, rel=1e-3), name


def test_fits_apparent_mass_only_data():
    spec = load_model(EXAMPLE)
    data = synthetic(spec, TRUE_3DOF, keys=("apm_mag", "apm_phase"))
    result = fit_model(spec, data, starts=2, seed=0)
    assert result.gof["stht_mag"] is None and result.gof["dpmi_phase"] is None
    assert result.gof["apm_mag"] > 0.999


def test_mean_fit_reaches_0_90_on_table_3_1():
    result = fit_model(load_model("gan2015-vertical"), target_data("vertical"), starts=4, seed=0)
    assert result.mean_gof >= 0.90
    assert result.solver["status"] == "Solve_Succeeded"
    assert all(b >= 0 for b in result.standard_errors.values())


def test_dominate_fit_beats_every_table_3_5_value():
    spec = load_model("gan2015-vertical")
    result = fit_model(spec, target_data("vertical"), objective="dominate", starts=3, seed=0)
    published = reference_gof("gan2015-vertical")
    for key in GOF_KEYS:
        assert result.gof[key] >= published[key], key
    assert result.mean_gof >= 0.895
    for name, value in result.parameters.items():  # inside the Table 3.3 bounds
        assert spec.bounds[name].lower * (1 - 1e-9) <= value <= spec.bounds[name].upper * (1 + 1e-9)


def test_thesis_mode_averages_three_per_function_fits():
    spec = load_model("gan2015-vertical")
    result = fit_model(spec, target_data("vertical"), mode="thesis", starts=1)
    assert set(result.per_function) == {"stht", "dpmi", "apm"}
    for name in spec.parameter_names:
        mean = np.mean([s[name] for s in result.per_function.values()])
        assert result.parameters[name] == pytest.approx(mean, rel=1e-12)


def test_start_points_are_seeded_and_inside_log_bounds():
    spec = load_model("gan2015-vertical")
    a = start_points(spec.bounds, spec.parameter_names, 5, seed=3)
    b = start_points(spec.bounds, spec.parameter_names, 5, seed=3)
    assert np.array_equal(a, b)
    lower = np.log([spec.bounds[n].lower for n in spec.parameter_names])
    upper = np.log([spec.bounds[n].upper for n in spec.parameter_names])
    assert np.all((a >= lower) & (a <= upper))


def test_golden_joint_fit_regression():
    """Identified parameters of the 2-start joint mean fit (seed 0) against tests/golden/.

    Tolerances: parameters 1 % relative, GOF 0.002 absolute (IPOPT's converged optimum; the
    slack covers BLAS and platform differences, not a change of optimum).
    """
    golden = json.loads(GOLDEN.read_text())
    result = fit_model(load_model("gan2015-vertical"), target_data("vertical"), starts=2, seed=0)
    for name, value in golden["parameters"].items():
        assert result.parameters[name] == pytest.approx(value, rel=0.01), name
    for key, value in golden["gof"].items():
        assert result.gof[key] == pytest.approx(value, abs=0.002), key
