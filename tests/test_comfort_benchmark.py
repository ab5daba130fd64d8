"""Records carry the comfort metrics; the comfort-weighted designs against the raw-error ones
on the ISO 8608 road scenario on the validated rig twin (the issue's judged measurement).

Measured (seed 0, rig-road-iso8608: class B road at 10 m/s, validated twin, Wk r.m.s. at the
seat pan over the last 10 s, uncontrolled 0.500 m/s^2; command in V):

    fxlms-broadband  raw 0.426 m/s^2, cmd 0.1215 V | Wk-weighted 0.449 m/s^2, cmd 0.1290 V
                     comfort gain -0.46 dB at 6 % more command: the weighted design is WORSE
    lqg              raw 0.326 m/s^2, cmd 0.4719 V | Wk-weighted 0.313 m/s^2, cmd 0.4834 V
                     comfort gain +0.36 dB at 2.4 % more command

so neither meets "lower weighted r.m.s. at no more command power". The test asserts what holds.
"""

import numpy as np
import pytest

from design.benchmark.comfort import comfort_comparison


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
