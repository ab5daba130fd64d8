"""The validated rig twin: realism option, thesis units, the peak measure, the on-line rule,
FF+PI thesis settings, the validation table's form and the calibrate command."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design import metrics
from design.benchmark import benchmark_case, with_realism
from design.benchmark.benchmark_case import make_case, reference_signal
from design.controllers import design_controller, rules
from design.controllers.online import OnlineOptions, with_identification_noise
from design.plants import build_plant
from design.plants.rig_twin_kernel import RP_GAIN, RP_REAL
from design.plants.shaker_table import actual_base
from design.plants.simulation import simulate
from design.plants.twin_validation import _row, format_validation
from design.scenarios import base_signal, get_scenario
from seatbase.errors import InputError
from sysid.paths import PathModel

FS = 1000.0


def test_realism_option_and_units():
    ideal = build_plant("rig-twin", realism="ideal")
    twin = build_plant("rig-twin")
    assert ideal.params[RP_REAL] == 0.0 and ideal.command_unit == "N"
    assert ideal.command_limit == pytest.approx(2232.0)
    assert twin.description["realism"] == "validated" and twin.command_unit == "V"
    assert twin.command_limit == 10.0
    assert twin.params[RP_GAIN] == pytest.approx(223.2)       # 2 x 111.6 N/V
    # 0.4 N^2 per actuator (the xPC signal's unit, thesis 5.2.3) through 111.6 N/V
    assert twin.identification_command_rms == pytest.approx(math.sqrt(4981.8) / 111.6)
    assert twin.description["online_noise_variance"] == pytest.approx(0.4 / 111.6**2)
    assert twin.description["sensor_v_per_m_s2"] == pytest.approx(8.0 / 9.80665)
    with pytest.raises(InputError, match="realism"):
        build_plant("rig-twin", realism="perfect")


def test_validated_twin_is_seeded_and_imperfect():
    twin = build_plant("rig-twin", measurement_noise=False)
    n = 4000
    base = np.sin(2 * np.pi * 6.0 * np.arange(n) / FS)
    y0 = simulate(twin, base, np.zeros(n), seed=3)
    assert np.array_equal(y0, simulate(twin, base, np.zeros(n), seed=3))
    assert not np.array_equal(y0, simulate(twin, base, np.zeros(n), seed=4))  # drive noise
    ideal = build_plant("rig-twin", realism="ideal", measurement_noise=False)
    y_i = simulate(ideal, base, np.zeros(n), seed=3)
    assert np.array_equal(y_i, simulate(ideal, base, np.zeros(n), seed=4))   # no noise at all


def test_table_motion_is_seeded_and_only_on_the_validated_twin():
    twin = build_plant("rig-twin")
    n = 20000
    demand = np.sin(2 * np.pi * 6.0 * np.arange(n) / FS)
    a = actual_base(twin, demand, 3)
    assert np.array_equal(a, actual_base(twin, demand, 3))
    assert not np.array_equal(a, actual_base(twin, demand, 4))
    err = a - demand
    assert 0.01 < np.std(err) < 0.5          # wander, distortion and floor, not a new signal
    ideal = build_plant("rig-twin", realism="ideal")
    assert np.array_equal(actual_base(ideal, demand, 3), demand)


def test_reference_accelerometer_reads_the_table():
    sc = get_scenario("rig-single-6hz-sp1")
    case = make_case(sc, 0)
    twin = case.plant
    base = benchmark_case.table_base(case)
    ref = reference_signal(twin, base, 0)
    demand = base_signal(sc, 0, FS).base_m_s2
    assert np.std(ref - base) == pytest.approx(twin.sensor_noise_rms, rel=0.05)
    assert np.std(base - demand) > 3 * twin.sensor_noise_rms   # the table's own error


def test_dac_range_clips_the_command():
    twin = build_plant("rig-twin", measurement_noise=False)
    n = 500
    zeros = np.zeros(n)
    a = simulate(twin, zeros, np.full(n, 10.0), seed=1)
    b = simulate(twin, zeros, np.full(n, 25.0), seed=1)
    assert np.array_equal(a, b)


def test_peak_attenuation_measures_the_drop_and_counts_the_floor():
    t = np.arange(int(10 * FS)) / FS
    rng = np.random.default_rng(0)
    off = np.sin(2 * np.pi * 6.0 * t + 0.3)
    on = 0.1 * np.sin(2 * np.pi * 6.0 * t[:6000] + 1.0)
    assert metrics.peak_attenuation_db(off, on, FS, 6.0) == pytest.approx(20.0, abs=0.2)
    floor = 0.01 * rng.standard_normal(t.size)
    drop = metrics.peak_attenuation_db(off, floor, FS, 6.0)   # no tone left: the floor counts
    assert 30.0 < drop < 70.0
    with pytest.raises(InputError):
        metrics.peak_attenuation_db(off, on, FS, 900.0)


def test_online_rule_from_the_rigs_step_sizes():
    # a path gain that is flat makes tau_k = tau_off mu_anchor / mu_k: the rig's on-line steps
    # against its off-line 6 Hz step, geometric mean over the 23 steps of 8.2 and Tables 8.1-8.3
    steps = rules.thesis_step_sizes()
    mus = [mu for name in rules.RIG_ONLINE_TABLES for mu in steps[name].values()]
    assert len(mus) == 23
    flat = 0.25 * 5e-3 / np.exp(np.mean(np.log(mus)))
    assert rules.rig_online_time_constant_s(lambda path, f: 1.0) == pytest.approx(flat)
    # path 2 twice as sensitive: its 9 steps (8.2 and Table 8.3) converge twice as fast
    both = rules.rig_online_time_constant_s(lambda path, f: 2.0 if path == 2 else 1.0)
    assert both == pytest.approx(flat * 0.5 ** (9 / 23))
    twin = build_plant("rig-twin")
    assert twin.online_time_constant_s == 2.23
    options = with_identification_noise(OnlineOptions(command_limit=10.0,
                                                      frequencies_hz=(6.0,)), 0.4,
                                        twin.online_time_constant_s)
    taps = np.zeros(128)
    taps[1:4] = [0.02, 0.05, 0.01]
    path = PathModel(kind="fir", fs_hz=FS, input="command", output="seat_pan", taps=taps)
    ctrl = design_controller("fxlms-online", path, None, options)
    online = ctrl.config["coefficients"]["online"]
    assert online["aux_noise_variance"] == 0.4
    assert options.time_constant_s == 2.23
    fast = design_controller("fxlms-online", path, None,
                             dataclasses.replace(options, time_constant_s=0.25))
    assert ctrl.params.tolist() != fast.params.tolist()   # the slower time constant


def test_ffpi_thesis_settings_scale_with_the_input_unit():
    taps = np.zeros(64)
    taps[2] = 0.05
    path = PathModel(kind="fir", fs_hz=FS, input="command", output="seat_pan", taps=taps)
    one = design_controller("ffpi", path, None, frequencies_hz=[6.0], settings="table-6.2")
    scaled = design_controller("ffpi", path, None, frequencies_hz=[6.0], settings="table-6.2",
                               input_v_per_unit=0.01)
    c1, c2 = one.config["coefficients"], scaled.config["coefficients"]
    assert c1["lead_lag"]["gain"] == 1600.0 and c2["lead_lag"]["gain"] == pytest.approx(16.0)
    assert c2["pi"]["kp"] == pytest.approx(0.1) and c2["lead_lag"]["zero"] == 0.993
    harm = design_controller("ffpi", path, None, frequencies_hz=[2.0],
                             settings="section-6.3.2")
    assert harm.config["coefficients"]["lead_lag"]["gain"] == 800.0
    with pytest.raises(InputError, match="input_v_per_unit"):
        design_controller("ffpi", path, None, frequencies_hz=[6.0], settings="table-6.2",
                          input_v_per_unit=-1.0)


def test_with_realism_only_touches_rig_scenarios():
    rig = with_realism(get_scenario("rig-single-6hz-sp1"), "ideal")
    assert rig.plant_options["realism"] == "ideal"
    sim = get_scenario("sim-single-6hz")
    assert with_realism(sim, "ideal") is sim


def test_adaptation_period_is_a_settling_time():
    from design.plants.twin_validation import adaptation_period_s

    fs = 100.0
    t = np.arange(int(40 * fs)) / fs
    off = np.sin(2 * np.pi * 6.0 * t)
    gain = np.where(t < 5.0, 1.0, np.where(t < 6.0, 0.01, np.where(t < 10.0, 0.5, 0.01)))
    on = gain * off
    sc = dataclasses.replace(get_scenario("rig-single-6hz-sp1"), switch_on_s=0.0,
                             duration_s=40.0, evaluate_s=10.0)
    data = dataclasses.make_dataclass("D", ["scenario", "fs_hz", "sensor_names", "off", "on"])(
        sc, fs, ("seat_pan",), off[:, None], on[:, None])
    # 40 dB first reached at 5-6 s, but it settles only after the relapse at 6-10 s
    assert adaptation_period_s(data)[0] == pytest.approx(11.0, abs=1.0)


def test_validation_rows_and_table():
    ok = _row("tone", 20.0, 17.0, (14.0, 26.0))
    miss = _row("more than", 15.0, 12.0, (15.0, math.inf), unit="dB")
    assert ok["within"] and not miss["within"] and miss["band"] == [15.0, None]
    assert set(ok) >= {"result", "thesis", "twin", "band", "held_out", "within"}
    text = format_validation({"calibrated": {"x": 1.0}, "rows": [ok, miss]})
    assert "OUT" in text and "1 of 2" in text


def test_calibrate_options_are_exclusive(capsys):
    from activeseat.cli import main

    assert main(["calibrate", "--fit", "--validate"]) == 2
    assert "not allowed" in capsys.readouterr().err


def test_shipped_online_time_constant_is_the_derived_one():
    from design.plants.rig_twin_setup import load_rig_parameters
    from design.plants.twin_validation import derive_online_time_constant_s

    shipped = load_rig_parameters()["validated"]["online_time_constant_s"]
    assert derive_online_time_constant_s() == shipped
