"""A seat the workbench has never seen, benchmarked as a user would: white-noise recordings,
``identify`` S and P, a PLANT.toml, ``benchmark --plant --scenario`` with a recorded base, then
the exported controller in the seat's own loop."""

import json

import numpy as np
import pytest
import scipy.signal

from activeseat.cli import main
from design import benchmark
from design.export import load_controller
from design.plants.simulation import write_simulated_recording
from sysid.paths import PathModel, save_path
from sysid.timeseries import write_recording

FS = 1000.0


def _seat_paths():
    """A seat unlike the rig: two lightly damped modes and a 3-sample delay in S, one mode in
    P (continuous models sampled through a zero-order hold, as FIR taps)."""
    def fir(num, den, delay, n=400):
        b, a, _ = scipy.signal.cont2discrete((num, den), 1 / FS, method="zoh")
        h = scipy.signal.lfilter(np.ravel(b), a, np.r_[1.0, np.zeros(n - 1)])
        return np.r_[np.zeros(delay), h][:n]

    w1, w2, wp = 2 * np.pi * 9.0, 2 * np.pi * 23.0, 2 * np.pi * 4.5
    s_num = np.polyadd(np.polymul([0.8 * w1**2], [1, 2 * 0.3 * w2, w2**2]),
                       np.polymul([0.5 * w2**2], [1, 2 * 0.08 * w1, w1**2]))
    s_den = np.polymul([1, 2 * 0.08 * w1, w1**2], [1, 2 * 0.3 * w2, w2**2])
    secondary = fir(s_num, s_den, 3)
    primary = fir([wp**2], [1, 2 * 0.15 * wp, wp**2], 1)
    return secondary, primary


@pytest.fixture(scope="module")
def seat(tmp_path_factory):
    """The true seat as a PLANT.toml (its exact paths) and its white-noise recordings."""
    folder = tmp_path_factory.mktemp("seat")
    s_true, p_true = _seat_paths()
    save_path(folder / "true_S.json", PathModel("fir", FS, "command", "error", s_true))
    save_path(folder / "true_P.json", PathModel("fir", FS, "base_accel", "error", p_true))
    (folder / "TRUE.toml").write_text('kind = "identified"\nsecondary = "true_S.json"\n'
                                      'primary = "true_P.json"\ncommand_limit = 50.0\n'
                                      "sensor_noise_rms = 0.005\n")
    truth = benchmark.scenario_plant(benchmark.resolve_scenario(
        "sim-single-6hz", str(folder / "TRUE.toml")))
    rng = np.random.default_rng(11)
    n = round(30 * FS)
    u, b = rng.standard_normal(n), rng.standard_normal(n)
    write_simulated_recording(truth, folder / "s_rec.csv", np.zeros(n), u, seed=1)
    write_simulated_recording(truth, folder / "p_rec.csv", b, np.zeros(n), seed=2)
    # a recorded base: a wandering 6 Hz tone over band-limited random motion (m/s^2)
    t = np.arange(round(50 * FS)) / FS
    phase = np.cumsum(3.0 * rng.standard_normal(t.size)) / np.sqrt(FS)
    sos = scipy.signal.butter(4, [1.0, 20.0], btype="band", fs=FS, output="sos")
    floor = scipy.signal.sosfilt(sos, rng.standard_normal(t.size))
    base = 0.8 * np.sin(2 * np.pi * 6.0 * t + phase) + 0.3 * floor / np.std(floor)
    write_recording(folder / "flight.csv", FS, {"base_accel": base}, {"base_accel": "m/s^2"})
    (folder / "SCEN.toml").write_text(
        'description = "cabin floor, recorded"\n'
        'base = { file = "flight.csv", channel = "base_accel" }\n'
        "targets_hz = [6.0]\nswitch_on_s = 5.0\nduration_s = 45.0\nevaluate_s = 10.0\n")
    return folder


def test_prediction_from_files_matches_the_seat_and_the_bound_holds(seat):
    for role, rec, channel in (("S", "s_rec.csv", "command"), ("P", "p_rec.csv", "base_accel")):
        assert main(["identify", "--data", str(seat / rec), "--input", channel, "--output",
                     "error", "--method", "fir", "--taps", "400", "--out",
                     str(seat / f"{role}.json")]) == 0
    (seat / "PLANT.toml").write_text('kind = "identified"\nsecondary = "S.json"\n'
                                     'primary = "P.json"\ncommand_limit = 50.0\n')
    bench = seat / "BENCH.json"
    assert main(["benchmark", "--plant", str(seat / "PLANT.toml"), "--scenario",
                 str(seat / "SCEN.toml"), "--controller", "fxlms", "--out", str(bench)]) == 0
    predicted = json.loads(bench.read_text())["runs"][0]
    assert main(["design", "--secondary", str(seat / "S.json"), "--primary",
                 str(seat / "P.json"), "--controller", "fxlms", "--frequencies", "6",
                 "--command-limit", "50", "--out", str(seat / "fxlms.json")]) == 0
    exported = load_controller(seat / "fxlms.json")
    in_seat = benchmark.resolve_scenario(str(seat / "SCEN.toml"), str(seat / "TRUE.toml"))
    achieved = benchmark.simulate_run(in_seat, "fxlms", 0, controller=exported).record
    p, a = predicted["attenuation_db"]["error"]["6"], achieved["attenuation_db"]["error"]["6"]
    assert 5.0 < a < 40.0 and 5.0 < p < 40.0, (p, a)
    assert abs(p - a) <= 3.0, (p, a)
    for record in (predicted, achieved):
        assert record["bound_db"]["error"]["6"] >= record["attenuation_db"]["error"]["6"] - 1.0
    # the noise level came from P's residual on its recording (no sensor_noise_rms given)
    plant = benchmark.scenario_plant(benchmark.resolve_scenario(
        str(seat / "SCEN.toml"), str(seat / "PLANT.toml")))
    assert plant.sensor_noise_rms == pytest.approx(0.005, rel=0.2)


@pytest.mark.parametrize("plant_text, message", [
    ('kind = "identified"\nsecondary = "missing.json"\nprimary = "true_P.json"\n'
     "command_limit = 1.0\n", "secondary: "),
    ('kind = "identified"\nsecondary = "true_S.json"\nprimary = "true_P.json"\n'
     "command_limit = 1.0\nsensor_noise_rms = 0.1\ncolour = 3\n", "unknown key 'colour'"),
    ('kind = "identified"\nsecondary = "true_S.json"\nprimary = "slow_P.json"\n'
     "command_limit = 1.0\nsensor_noise_rms = 0.1\n", "rates must agree"),
    ('kind = "identified"\nsecondary = "true_S.json"\nprimary = "true_P.json"\n'
     "sensor_noise_rms = 0.1\n", "command_limit: is missing"),
])
def test_bad_plant_files_are_one_line_errors(seat, tmp_path, capsys, plant_text, message):
    save_path(seat / "slow_P.json", PathModel("fir", 500.0, "base_accel", "error",
                                              np.r_[0.0, 1.0, 0.5]))
    plant = seat / "BAD.toml"
    plant.write_text(plant_text)
    out = tmp_path / "b.json"
    code = main(["benchmark", "--plant", str(plant), "--scenario", "sim-single-6hz",
                 "--controller", "fxlms", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1 and str(plant) in err
    assert not out.exists()


@pytest.mark.parametrize("scenario_text, message", [
    ('description = "x"\nbase = { file = "flight.csv", channel = "nope" }\ntargets_hz = [6.0]\n',
     "nope"),
    ('description = "x"\nbase = { file = "flight.csv", channel = "base_accel" }\n'
     "targets_hz = [6.0]\nduration_s = 500.0\n", "needs 500 s"),
    ('description = "x"\n[[segments]]\nstart_s = 0.0\nfrequencies_hz = [600.0]\n',
     "Nyquist"),
    ('description = "x"\nwind = 3\n[[segments]]\nstart_s = 0.0\nfrequencies_hz = [6.0]\n',
     "unknown key 'wind'"),
])
def test_bad_scenario_files_are_one_line_errors(seat, tmp_path, capsys, scenario_text, message):
    scenario = seat / "BADSCEN.toml"
    scenario.write_text(scenario_text)
    out = tmp_path / "b.json"
    code = main(["benchmark", "--plant", str(seat / "TRUE.toml"), "--scenario", str(scenario),
                 "--controller", "fxlms", "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_no_gain_at_a_target_is_refused(seat, tmp_path, capsys):
    notch = np.r_[0.0, 1.0, -2 * np.cos(2 * np.pi * 6.0 / FS), 1.0]  # zero at 6 Hz
    save_path(seat / "notch_S.json", PathModel("fir", FS, "command", "error", notch))
    (seat / "NOTCH.toml").write_text('kind = "identified"\nsecondary = "notch_S.json"\n'
                                     'primary = "true_P.json"\ncommand_limit = 1.0\n'
                                     "sensor_noise_rms = 0.0\n")
    out = tmp_path / "b.json"
    assert main(["benchmark", "--plant", str(seat / "NOTCH.toml"), "--scenario",
                 "sim-single-6hz", "--controller", "fxlms", "--out", str(out)]) == 2
    assert "no gain at 6 Hz" in capsys.readouterr().err and not out.exists()


def test_shipped_scenarios_are_the_files(tmp_path):
    from design.scenarios import load_scenario, shipped_scenarios

    suite = shipped_scenarios()
    assert "rig-single-6hz-sp1" in suite and len(suite) >= 11
    assert benchmark.suite_names() == tuple(sorted(suite))
    copy = tmp_path / "mine.toml"
    copy.write_text((benchmark.resolve_scenario("rig-mass-change").name and "")
                    + 'description = "6 Hz, mass change"\nplant = "rig-twin"\n'
                    'error_sensor = "seat_pan"\npeak_g = 0.1\n'
                    "[plant_options]\nmass_change = [30.0, 85.0, 2.0]\n"
                    "[[segments]]\nstart_s = 0.0\nfrequencies_hz = [6.0]\n")
    mine = load_scenario(copy)
    assert mine.plant_options["mass_change"] == (30.0, 85.0, 2.0)
    assert mine.peak_m_s2 == pytest.approx(0.1 * 9.80665)


def test_design_takes_the_time_constant_and_writes_it_back(seat, tmp_path):
    save_path(seat / "S2.json", PathModel("fir", FS, "command", "error", _seat_paths()[0]))
    files = {}
    for name, extra in (("default", []), ("slow", ["--time-constant-s", "2"])):
        files[name] = tmp_path / f"{name}.json"
        assert main(["design", "--secondary", str(seat / "S2.json"), "--controller", "fxlms",
                     "--frequencies", "6", *extra, "--out", str(files[name])]) == 0
    default, slow = load_controller(files["default"]), load_controller(files["slow"])
    assert (default.options.time_constant_s, slow.options.time_constant_s) == (0.25, 2.0)
    # the normalised step alpha = 2 / (tau fs): eight times smaller
    ratio = (default.config["coefficients"]["step_sizes"][0]
             / slow.config["coefficients"]["step_sizes"][0])
    assert ratio == pytest.approx(8.0)
