"""Model library, frequency responses and GOF: reproductions of the thesis's Table 3.5."""

import casadi as ca
import numpy as np
import pytest

from fitting.compare import compare_models, target_data
from fitting.data import GOF_KEYS
from fitting.gof import aligned_phase_deg, gof, gof_table, reference_gof, table_3_5_models
from fitting.model_response import assemble, frequency_response, mechanical_system, response_real
from fitting.models import library, load_model, thesis_parameters

VERTICAL_REPRODUCTION = {  # Table 3.4 parameters on Table 3.1, in %
    "stht_mag": 90.3, "stht_phase": 84.0, "dpmi_mag": 82.5,
    "dpmi_phase": 78.4, "apm_mag": 88.1, "apm_phase": 85.7,
}


def test_vertical_reproduces_table_3_5_within_2_points():
    spec = load_model("gan2015-vertical")
    table = gof_table(spec, thesis_parameters("gan2015-vertical"), target_data("vertical"))
    published = reference_gof("gan2015-vertical")
    for key in GOF_KEYS:
        assert abs(table[key] - published[key]) <= 0.02, key
        assert 100 * table[key] == pytest.approx(VERTICAL_REPRODUCTION[key], abs=0.05), key


@pytest.mark.parametrize("name", ["wan-schimmels", "boileau-rakheja"])
def test_vertical_comparison_models_reproduce_table_3_5(name):
    table = gof_table(load_model(name), thesis_parameters(name), target_data("vertical"))
    for key, value in reference_gof(name).items():
        assert abs(table[key] - value) <= 0.002, key


def test_library_loads_and_every_table_3_5_model_has_published_parameters():
    assert set(library()) >= {"gan2015-vertical", "gan2015-fore-and-aft", "wan-schimmels",
                              "boileau-rakheja", "stein", "qiu-griffin"}
    for name in (*table_3_5_models("vertical"), *table_3_5_models("fore-and-aft")):
        spec = load_model(name)
        assert set(thesis_parameters(name)) == set(spec.parameter_names)


def test_mechanical_system_matches_the_printed_matrices():
    p = thesis_parameters("gan2015-vertical")
    system = mechanical_system(load_model("gan2015-vertical"), p)
    assert system.body_names == ("lower_torso", "viscera", "arms", "upper_torso", "head")
    assert system.head_index == 4
    k = system.stiffness_n_per_m
    assert k[0, 0] == p["k1"] + p["k2"] + p["k41"]
    assert k[3, 3] == p["k3"] + p["k4"] + p["k41"] + p["k5"]
    assert k[0, 3] == -p["k41"] and k[2, 3] == -p["k3"] and k[1, 3] == -p["k4"]
    assert np.allclose(k, k.T)
    assert system.damping_n_s_per_m[1, 1] == p["c2"] + p["c4"]
    assert np.array_equal(system.mass_kg, np.diag([p[f"m{i}"] for i in range(1, 6)]))
    assert np.array_equal(system.seat_stiffness_n_per_m, [p["k1"], 0, 0, 0, 0])
    assert np.array_equal(system.seat_damping_n_s_per_m, [p["c1"], 0, 0, 0, 0])


def test_apparent_mass_is_impedance_over_jw_and_tends_to_total_mass():
    spec = load_model("gan2015-vertical")
    p = thesis_parameters("gan2015-vertical")
    f = np.array([0.01, 1.0, 5.0])
    r = frequency_response(spec, p, f)
    assert np.allclose(r["apm"], r["dpmi"] / (2j * np.pi * f))
    total = sum(p[f"m{i}"] for i in range(1, 6))
    assert r["apm"][0] == pytest.approx(total, rel=1e-3)
    assert r["stht"][0] == pytest.approx(1.0, rel=1e-3)


@pytest.mark.parametrize("name", library())
def test_casadi_response_equals_numpy_response(name):
    spec = load_model(name)
    p = thesis_parameters(name)
    w = ca.SX.sym("w")
    fn = ca.Function("r", [w], [response_real(assemble(spec, p, zero=ca.SX(0)), w)])
    for f in (0.7, 4.5, 13.0):
        got = np.asarray(fn(2 * np.pi * f)).ravel()
        ref = frequency_response(spec, p, np.array([f]))
        want = [ref[k][0] for k in ("stht", "dpmi", "apm")]
        assert np.allclose(got[0::2] + 1j * got[1::2], want, rtol=1e-9)


def test_fore_and_aft_force_sign_gives_the_measured_dpmi_phase():
    # Table 3.2: DPMI phase +83 deg at 0.5 Hz; the force (kb + jw cb)(X0 - X1) gives it
    spec = load_model("gan2015-fore-and-aft")
    p = dict(thesis_parameters("gan2015-fore-and-aft"), cb=621.0)
    r = frequency_response(spec, p, np.array([0.5]))
    assert 60 < np.degrees(np.angle(r["dpmi"][0])) < 90


def test_gof_formula_and_phase_alignment():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    assert gof(y, y) == 1.0
    assert gof(y, y + 0.5) == pytest.approx(1 - np.sqrt(4 * 0.25 / 2) / 2.5)
    assert gof(-y, -y - 0.5) == gof(y, y + 0.5)  # normalised by the absolute mean
    h = np.exp(1j * np.radians([-170.0, -190.0, -200.0]))
    assert np.allclose(aligned_phase_deg(h, [190.0, 170.0, 160.0]), [190.0, 170.0, 160.0])


def test_compare_shows_every_model_with_thesis_values_beside():
    comparison = compare_models("fore-and-aft", starts=1)
    models = [row["model"] for row in comparison["rows"]]
    for name in ("gan2015-fore-and-aft", "stein", "qiu-griffin"):
        assert name in models
    assert comparison["rows"][0]["thesis"]["stht_mag"] == pytest.approx(0.371)
    assert comparison["rows"][-1]["parameters"]  # the freshly fitted joint model
