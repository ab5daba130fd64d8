"""The validated rig twin: realism option, thesis units, the peak measure, the on-line rule,
FF+PI thesis settings, the validation table's form and the calibrate command."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from design import metrics
from design.benchmark import with_realism
from design.controllers import design_controller, rules
from design.controllers.online import OnlineOptions, with_identification_noise
from design.plants import build_plant
from design.plants.rig_twin_kernel import RP_GAIN, RP_REAL
from design.plants.validation import _row, format_validation
from design.scenarios import get_scenario
from fitting.errors import InputError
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
    assert twin.identification_command_rms == pytest.approx(math.sqrt(0.4))
    assert twin.description["online_noise_variance"] == 0.4
    with pytest.raises(InputError, match="realism"):
        build_plant("rig-twin", realism="perfect")


def test_validated_twin_is_seeded_and_imperfect():
    twin = build_plant("rig-twin", measurement_noise=False)
    n = 4000
    base = np.sin(2 * np.pi * 6.0 * np.arange(n) / FS)
    y0 = twin.simulate(base, np.zeros(n), seed=3)
    assert np.array_equal(y0, twin.simulate(base, np.zeros(n), seed=3))
    assert not np.array_equal(y0, twin.simulate(base, np.zeros(n), seed=4))  # table wander
    ideal = build_plant("rig-twin", realism="ideal", measurement_noise=False)
    y_i = ideal.simulate(base, np.zeros(n), seed=3)
    assert np.array_equal(y_i, ideal.simulate(base, np.zeros(n), seed=4))   # no noise at all


def test_dac_range_clips_the_command():
    twin = build_plant("rig-twin", measurement_noise=False)
    n = 500
    zeros = np.zeros(n)
    a = twin.simulate(zeros, np.full(n, 10.0), seed=1)
    b = twin.simulate(zeros, np.full(n, 25.0), seed=1)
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


def test_online_rule_at_thesis_noise():
    assert rules.time_constant_for_misadjustment(rules.ONLINE_MISADJUSTMENT, FS) == 2.0
    with pytest.raises(InputError):
        rules.time_constant_for_misadjustment(0.0, FS)
    options = with_identification_noise(OnlineOptions(command_limit=10.0,
                                                      frequencies_hz=(6.0,)), 0.4)
    taps = np.zeros(128)
    taps[1:4] = [0.02, 0.05, 0.01]
    path = PathModel(kind="fir", fs_hz=FS, input="command", output="seat_pan", taps=taps)
    ctrl = design_controller("fxlms-online", path, None, options)
    online = ctrl.config["coefficients"]["online"]
    assert online["aux_noise_variance"] == 0.4
    fast = design_controller("fxlms-online", path, None,
                             dataclasses.replace(options, misadjustment=None))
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
