"""The robustness map (design.robustness, ``activeseat robustness``) on a linear identified plant.

The plant is built from generated PATH.json files: S a lightly damped mode (20 Hz, damping
0.05) behind a 3-sample delay, long enough (1024 taps) for its ringing to die, P a damped
5 Hz mode; a 6 Hz tone. The fxlms controller is designed on the same S with its default step
(normalised, tau 0.25 s), so the model's own phase error is zero and the map's phase error is
the whole phase error the loop sees.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import scipy.signal

from activeseat.cli import main
from design.export import design_from_files, write_controller
from design.robustness import (
    parse_grid,
    predicted_edge_deg,
    robustness_map,
    robustness_png,
)
from seatbase.errors import InputError
from sysid.paths import PathModel, save_path

FS = 1000.0
PHASES = tuple(float(p) for p in range(-150, 151, 10))


def _taps(num, den, delay, n=1024):
    b, a, _ = scipy.signal.cont2discrete((num, den), 1 / FS, method="zoh")
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return np.r_[np.zeros(delay), scipy.signal.lfilter(np.ravel(b), a, impulse)][:n]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robust")
    w = 2 * np.pi * 20.0
    s_taps = _taps([1.5 * w**2], [1, 2 * 0.05 * w, w**2], 3)
    wp = 2 * np.pi * 5.0
    p_taps = _taps([wp**2], [1, 2 * 0.3 * wp, wp**2], 1)
    save_path(folder / "S.json", PathModel("fir", FS, "command", "error", s_taps))
    save_path(folder / "P.json", PathModel("fir", FS, "base_accel", "error", p_taps))
    (folder / "PLANT.toml").write_text('kind = "identified"\nsecondary = "S.json"\n'
                                       'primary = "P.json"\ncommand_limit = 10.0\n'
                                       "sensor_noise_rms = 0.003\n")
    (folder / "SCEN.toml").write_text('description = "6 Hz tone"\nswitch_on_s = 2.0\n'
                                      "duration_s = 10.0\nevaluate_s = 3.0\npeak_m_s2 = 1.0\n"
                                      "[[segments]]\nstart_s = 0.0\nfrequencies_hz = [6.0]\n"
                                      "amplitudes = [1.0]\n")
    controller = design_from_files("fxlms", folder / "S.json", folder / "P.json",
                                   frequencies_hz=[6.0], command_limit=10.0)
    write_controller(folder / "C.json", controller)
    return {k: folder / v for k, v in (("plant", "PLANT.toml"), ("scenario", "SCEN.toml"),
                                       ("controller", "C.json"), ("folder", "."))}


@pytest.fixture(scope="module")
def zero_db_row(files):
    return robustness_map(files["controller"], str(files["plant"]), str(files["scenario"]),
                          (0.0,), PHASES, seed=0)


def _at(result, phase):
    return next(p for p in result.points if p.phase_error_deg == phase)


def test_the_stability_edge_lies_between_80_and_100_degrees(zero_db_row):
    edge = zero_db_row.stability_edge
    for side, sign in (("negative", -1), ("positive", 1)):
        assert 80.0 <= sign * edge[side]["diverged_deg"] <= 100.0, edge
        # every point inside the edge converges, every point beyond it diverges
        assert sign * edge[side]["stable_deg"] >= 70.0, edge
        for p in zero_db_row.points:
            if p.phase_error_deg * sign > 0:
                beyond = abs(p.phase_error_deg) >= abs(edge[side]["diverged_deg"])
                assert p.diverged == beyond, p
    assert zero_db_row.model_phase_error_deg == pytest.approx(0.0, abs=1e-6)
    # the first-order edge (step x group delay, with the all-pass's) says the same
    predicted = zero_db_row.textbook["predicted_edge_deg"]
    assert 80.0 <= predicted["positive"] <= 90.0 and predicted["negative"] == -predicted[
        "positive"]


def test_it_converges_at_0_deg_and_diverges_at_150_deg(zero_db_row):
    good = _at(zero_db_row, 0.0)
    assert not good.diverged and good.reasons == ()
    assert good.attenuation_db["error"]["6"] > 40.0 and good.rms_attenuation_db > 30.0
    assert good.watchdog_events == 0 and good.saturated_fraction == 0.0
    assert good.force_peak < 10.0
    for phase in (-150.0, 150.0):
        bad = _at(zero_db_row, phase)
        assert bad.diverged and "amplification" in bad.reasons, bad
        assert bad.rms_attenuation_db < -10.0
        assert bad.force_peak == pytest.approx(10.0)   # at the command limit


def test_a_gain_error_only_rescales_the_step_below_the_edge(files):
    result = robustness_map(files["controller"], str(files["plant"]), str(files["scenario"]),
                            (-6.0, 0.0), (-60.0, 0.0, 60.0, 120.0), seed=1)
    for p in result.points:
        assert p.diverged == (p.phase_error_deg == 120.0), p
    assert [(p.gain_error_db, p.phase_error_deg) for p in result.points] == [
        (-6.0, -60.0), (-6.0, 0.0), (-6.0, 60.0), (-6.0, 120.0),
        (0.0, -60.0), (0.0, 0.0), (0.0, 60.0), (0.0, 120.0)]


def test_the_default_duration_covers_40_time_constants(files, zero_db_row):
    assert zero_db_row.time_constant_s == pytest.approx(0.25)
    assert zero_db_row.scenario["duration_s"] == pytest.approx(2.0 + 40 * 0.25 + 3.0)
    assert zero_db_row.scenario["scenario_duration_s"] == 10.0
    short = robustness_map(files["controller"], str(files["plant"]), str(files["scenario"]),
                           (0.0,), (0.0,), duration_s=6.0)
    assert short.scenario["duration_s"] == 6.0 and short.duration_rule == "given"


def test_the_first_order_edge():
    # no delay at all and a tiny step: the textbook 90 degrees
    assert predicted_edge_deg(1e-6, 0.0, 0.0, 6.0, FS) == {"negative": -90.0, "positive": 90.0}
    # a model that is already 30 degrees off moves the nominal edge by 30 on each side
    shifted = predicted_edge_deg(1e-6, 0.0, 30.0, 6.0, FS)
    assert shifted == {"negative": -120.0, "positive": 60.0}
    # a large group delay pulls the edge in
    assert predicted_edge_deg(0.008, 200.0, 0.0, 6.0, FS)["positive"] < 50.0


def test_the_cli_writes_the_map_and_the_plot(files, tmp_path, capsys):
    out, plot = tmp_path / "ROBUST.json", tmp_path / "ROBUST.png"
    code = main(["robustness", "--controller-file", str(files["controller"]), "--plant",
                 str(files["plant"]), "--scenario", str(files["scenario"]), "--gain-error-db",
                 "-6:0:6", "--phase-error-deg", "-120,0,120", "--seed", "2", "--duration-s", "8",
                 "--out", str(out), "--plot", str(plot)])
    assert code == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert doc["format"] == "activeseat-robustness"
    assert doc["controller"]["sha256"] and doc["controller"]["kind"] == "fxlms"
    assert doc["seed"] == 2 and doc["target_hz"] == 6.0 and doc["scenario"]["duration_s"] == 8
    # the syntax: a grid that starts with a minus sign is a value, not an option
    assert [(p["gain_error_db"], p["phase_error_deg"]) for p in doc["points"]] == [
        (g, p) for g in (-6.0, 0.0) for p in (-120.0, 0.0, 120.0)]
    assert [p["diverged"] for p in doc["points"]] == [True, False, True] * 2
    for key in ("gain_error_db", "phase_error_deg", "attenuation_db", "diverged", "force_peak",
                "watchdog_events", "saturated_fraction"):
        assert key in doc["points"][0]
    assert doc["stability_edge"]["positive"]["diverged_deg"] == 120.0
    assert doc["textbook"]["references"] and "cos" in doc["textbook"]["condition"]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_png_of_a_map(zero_db_row):
    png = robustness_png(zero_db_row)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


@pytest.mark.parametrize("text,values", [
    ("-6:6:3", (-6.0, -3.0, 0.0, 3.0, 6.0)), ("-150:150:10", PHASES), ("0", (0.0,)),
    ("90,-90, 0", (90.0, -90.0, 0.0)), ("6:-6:-6", (6.0, 0.0, -6.0)), ("0:1:0.4", (0.0, 0.4, 0.8)),
])
def test_grid_syntax(text, values):
    assert parse_grid(text, "--grid") == pytest.approx(values)


@pytest.mark.parametrize("text,needle", [
    ("", "empty"), ("0:10:0", "step is 0"), ("0:10:-1", "wrong sign"), ("a:1:1", "not a number"),
    ("1,,2", "not a number"), ("1,x", "not a number"), ("0:1", "start:stop:step"),
    ("nan", "not a number"), ("1,1", "repeated"), ("0:1e6:1e-3", "at most"),
])
def test_bad_grids(text, needle):
    with pytest.raises(InputError, match=needle):
        parse_grid(text, "--grid")


def _bad(capsys, argv, *files):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.startswith("activeseat: error:") and "\n" not in err, err
    for f in files:
        assert not f.exists()
    return err


def test_bad_inputs_are_one_line_and_write_nothing(files, tmp_path, capsys):
    out, plot = tmp_path / "R.json", tmp_path / "R.png"
    base = ["robustness", "--controller-file", str(files["controller"]), "--plant",
            str(files["plant"]), "--scenario", str(files["scenario"]), "--out", str(out),
            "--plot", str(plot)]
    cases = [
        (["--phase-error-deg", ""], "--phase-error-deg"),
        (["--phase-error-deg", "0:90:0"], "step is 0"),
        (["--gain-error-db", "6:-6:3"], "wrong sign"),
        (["--gain-error-db", "-6:6:0"], "step is 0"),
        (["--gain-error-db", "zero"], "not a number"),
        (["--duration-s", "1"], "--duration-s"),
        (["--seed", "-1"], "--seed"),
    ]
    for extra, needle in cases:
        assert needle in _bad(capsys, base + extra, out, plot)
    missing = tmp_path / "missing.json"
    assert "missing.json" in _bad(capsys, ["robustness", "--controller-file", str(missing),
                                           "--plant", str(files["plant"]), "--scenario",
                                           str(files["scenario"]), "--out", str(out)], out)
    broken = tmp_path / "broken.json"
    broken.write_text("{\"schema_version\": 1")
    _bad(capsys, ["robustness", "--controller-file", str(broken), "--plant", str(files["plant"]),
                  "--scenario", str(files["scenario"]), "--out", str(out)], out)
    assert "unknown scenario" in _bad(capsys, [*base[:5], "--scenario", "nope", "--out",
                                                       str(out)], out)
    assert "--plot" in _bad(capsys, [*base[:-2], "--plot", str(tmp_path / "R.svg")], out)
    other_rate = tmp_path / "other"
    other_rate.mkdir()
    s = json.loads((files["folder"] / "S.json").read_text())
    p = json.loads((files["folder"] / "P.json").read_text())
    for name, doc in (("S.json", s), ("P.json", p)):
        doc["fs_hz"] = 500.0
        (other_rate / name).write_text(json.dumps(doc))
    (other_rate / "PLANT.toml").write_text(files["plant"].read_text())
    assert "500 Hz" in _bad(capsys, [*base[:4], str(other_rate / "PLANT.toml"), *base[5:]],
                            out, plot)


def test_a_map_of_the_multichannel_fxlms_on_the_2x2_plant():
    # every kind runs the one loop, so the command path (here on both actuators) maps any kind
    from design import benchmark
    from design.scenarios import base_signal

    scenario = benchmark.resolve_scenario("rig-bounce-pitch")
    fs = benchmark.scenario_plant(scenario).fs_hz
    base_rms = float(np.std(base_signal(scenario, 0, fs).base_m_s2))
    controller = benchmark.design_for(scenario, "fxlms-mc", 0, base_rms)
    result = robustness_map(controller, None, scenario, (0.0,), (0.0, 150.0), duration_s=25.0)
    assert result.controller["kind"] == "fxlms-mc" and result.plant["name"] == "rig-twin-pitch"
    converged, diverged = result.points
    assert not converged.diverged, converged.reasons
    for sensor in scenario.error_sensors:
        assert min(converged.attenuation_db[sensor].values()) > 20.0
    assert diverged.diverged and diverged.phase_error_deg == 150.0
    assert result.stability_edge["positive"]["diverged_deg"] == 150.0
