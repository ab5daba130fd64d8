"""Records carry the comfort metrics; the comfort-weighted designs against the raw-error ones
on the ISO 8608 road scenario on the validated rig twin (the issue's judged measurement).

Measured (seed 0, rig-road-iso8608: class B road at 10 m/s, validated twin, Wk r.m.s. at the
seat pan over the last 10 s, uncontrolled 0.500 m/s^2; command in V):

    fxlms-broadband  raw 0.426 m/s^2, cmd 0.1215 V | Wk-weighted 0.449 m/s^2, cmd 0.1290 V
                     comfort gain -0.46 dB at 6 % more command: the weighted design is WORSE
    lqg              raw 0.326 m/s^2, cmd 0.4719 V | Wk-weighted 0.313 m/s^2, cmd 0.4834 V
                     comfort gain +0.36 dB at 2.4 % more command

At the kind's default effort weight neither meets "lower weighted r.m.s. at no more command
power"; the same effort weight is not the same command power in the two costs. On fronts over
the effort weight (design.benchmark.comfort_gain.equal_power_comparison, rho 1e-3 ... 1) the
Wk-weighted LQG reaches 0.302 m/s^2 (rho 0.1) at 0.4716 V, no more than the raw default's
0.4719 V: +0.66 dB at equal command (and at equal electrical power, 29.15 W against 29.41 W),
and at least +0.65 dB over every raw point the weighted front reaches. The broadband FXLMS
(no effort weight: its leakage, 1e-6 ... 3e-3, traces the fronts) stays below: the weighted
front reaches 0.4465 m/s^2 (leakage 3e-4, 0.0918 V) at no more than the raw default's 0.1215 V,
-0.41 dB; -0.42 to -0.16 dB against the 5 raw points it reaches. Why: README.
"""

import numpy as np
import pytest

from design.benchmark.comfort_gain import (
    LEAKAGE_GRID,
    comfort_comparison,
    equal_power_comparison,
    front_value_at,
)
from seatbase.errors import InputError


@pytest.fixture(scope="module")
def comparisons():
    return {c: comfort_comparison("rig-road-iso8608", c, 0) for c in ("fxlms-broadband", "lqg")}


def test_records_carry_the_error_sensors_comfort_block(comparisons):
    from design.benchmark import run

    record = run("rig-road-iso8608", "lqg", 0)
    block = record["comfort"]
    assert block["weighting"] == "Wk" and block["error_sensor"] == "seat_pan"
    assert block["wk_rms_before_m_s2"] == record["wk_rms_before"]["seat_pan"]
    assert block["gain_db"] == pytest.approx(
        20 * np.log10(block["wk_rms_before_m_s2"] / block["wk_rms_after_m_s2"]), abs=1e-12)
    assert set(record["comfort_gain_db"]) == set(record["wk_rms_before"])
    assert block["vdv_after_m_s1_75"] == record["vdv_after"]["seat_pan"]


def test_comfort_weighted_designs_on_the_road(comparisons):
    for c, out in comparisons.items():
        print(c, {k: out[k] for k in ("wk_rms_before_m_s2", "comfort_gain_db",
                                       "command_rms_ratio")}, out["raw"], out["weighted"])
        # every design makes the seat more comfortable than no control
        assert out["raw"]["comfort_gain_db"] > 0.5 and out["weighted"]["comfort_gain_db"] > 0.3
    lqg, fxlms = comparisons["lqg"], comparisons["fxlms-broadband"]
    # weighted states lower the LQG's Wk r.m.s. (measured +0.36 dB) ...
    assert lqg["comfort_gain_db"] > 0.2
    # ... at slightly more command (measured 1.024), not less
    assert 1.0 < lqg["command_rms_ratio"] < 1.1
    # the weighted broadband FXLMS does not reach the raw design's Wk r.m.s. (measured
    # -0.46 dB at 1.06 times the command): the shortfall reported in the README
    assert fxlms["comfort_gain_db"] < 0.0
    assert fxlms["weighted"]["watchdog_events"] == 0


def test_front_value_at_no_more_power_by_hand():
    power = [1.0, 2.0, 3.0, 2.5]
    value = [5.0, 3.0, 2.0, 4.0]          # (2.5, 4) is beaten by (2, 3): not on the front
    assert front_value_at(power, value, 2.5) == pytest.approx(2.5)   # between (2, 3), (3, 2)
    assert front_value_at(power, value, 9.0) == 2.0      # above the front: its top point
    assert front_value_at(power, value, 0.5) is None     # no point uses so little power


def test_weighted_lqg_front_lies_below_the_raw_one_at_equal_command():
    out = equal_power_comparison("rig-road-iso8608", "lqg", 0)
    print({k: v for k, v in out.items() if k != "points"})
    # measured +0.66 dB at the raw default's command (rho 1e-3, 0.4719 V) and electrical power
    assert out["comfort_gain_at_equal_command_db"] > 0.5
    assert out["comfort_gain_at_equal_electrical_power_db"] > 0.5
    # and below every raw point the weighted front reaches (measured least +0.65 dB, 6 of 7)
    assert out["least_gain_on_raw_front_db"] > 0.5 and out["raw_points_compared"] >= 5
    # the reading is at no more command: a weighted point at or below the raw default's
    best = min((r for r in out["points"]["weighted"]
                if r["command_rms"] <= out["raw_default"]["command_rms"]),
               key=lambda r: r["wk_rms_after_m_s2"])
    assert best["wk_rms_after_m_s2"] < out["raw_default"]["wk_rms_after_m_s2"]
    with pytest.raises(InputError, match="no effort_weight"):
        equal_power_comparison("rig-road-iso8608", "fxlms-broadband", 0)


def test_weighted_broadband_fxlms_stays_above_the_raw_front():
    """The shortfall, on fronts over the leakage: at no more command the weighted broadband
    FXLMS is less comfortable than the raw one (measured -0.41 dB; -0.42 to -0.16 dB)."""
    out = equal_power_comparison("rig-road-iso8608", "fxlms-broadband", 0, option="leakage",
                                 values=LEAKAGE_GRID)
    print({k: v for k, v in out.items() if k != "points"})
    assert out["comfort_gain_at_equal_command_db"] < 0.0
    assert out["largest_gain_on_raw_front_db"] < 0.0 and out["raw_points_compared"] >= 4
    assert all(r["watchdog_events"] == 0 for r in out["points"]["weighted"])


def test_records_weight_each_sensor_by_its_axis():
    """The record's comfort block weights ``*_pitch`` by We (rad/s^2), the rest by Wk."""
    from types import SimpleNamespace

    from design.benchmark.record import _comfort
    from sysid import iso2631

    fs, n = 1000.0, 6000
    rng = np.random.default_rng(3)
    off, on = rng.standard_normal((n, 2)), 0.5 * rng.standard_normal((n, 2))
    plant = SimpleNamespace(fs_hz=fs, sensor_names=("seat_pan_heave", "seat_pan_pitch"))
    scenario = SimpleNamespace(evaluate_s=3.0, error_sensor="seat_pan_pitch")
    out = _comfort(scenario, plant, SimpleNamespace(segment_bounds=[(0, n)]), off, on, 1000)
    assert out["comfort_weighting"] == {"seat_pan_heave": "Wk", "seat_pan_pitch": "We"}
    for c, (sensor, name) in enumerate(out["comfort_weighting"].items()):
        expected = np.sqrt(np.mean(iso2631.weight(on[:, c], fs, name)[n - 3000:] ** 2))
        assert out["wk_rms_after"][sensor] == pytest.approx(expected, rel=1e-12)
    # We and Wk differ on white noise: the pitch value is not a Wk value under another name
    assert out["wk_rms_after"]["seat_pan_pitch"] != pytest.approx(
        np.sqrt(np.mean(iso2631.weight(on[:, 1], fs, "Wk")[n - 3000:] ** 2)), rel=0.05)
    assert out["comfort"]["weighting"] == "We"
