"""ISO 2631-1 weightings (sysid.iso2631) against the standard's tabulated values; r.m.s. and VDV.

Tabulated values: ISO 2631-1:1997 Table 3 (Wk, Wd, Wf) and Table 4 (Wc, We), weighting factors
x 1000 at the nominal one-third-octave frequencies, as reproduced in a public ISO 2631 analysis
script found by code search (class ``ISO2631Analyzer``, "Exact frequency weightings from ISO
2631-1 Tables 3 and 4"). That copy has Wd = 212 at 10 Hz, out of line with its neighbours
(253 at 8 Hz, 161 at 12.5 Hz on a 1/f slope): the standard's value is 202, used here. The values
are rounded to three significant figures (two for the smallest Wf entries), so the test asks
for 1 % agreement of the analog weighting. The digital filters are checked against the analog
magnitude over 0.5-80 Hz at 1 kHz (1.5 %, the figure stated in the module).
"""

import math

import numpy as np
import pytest

from seatbase.errors import InputError
from sysid import iso2631

NOMINAL_HZ = [0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4, 0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5,
              3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80]
TABLE = {
    "Wk": [31.2, 48.6, 79.0, 121, 182, 263, 352, 418, 459, 477, 482, 484, 494, 531, 631, 804,
           967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132],
    "Wd": [62.4, 97.3, 158, 243, 365, 530, 713, 853, 944, 992, 1011, 1008, 968, 890, 776, 642,
           512, 409, 323, 253, 202, 161, 125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1],
    "We": [62.5, 97.5, 159, 245, 368, 536, 723, 862, 939, 941, 880, 772, 632, 512, 409, 323,
           253, 202, 160, 125, 100, 80.1, 62.5, 50.0, 39.9, 31.6, 24.7, 19.4, 14.8, 10.5],
    "Wc": [62.4, 97.2, 158, 243, 364, 527, 708, 843, 929, 972, 991, 1000, 1007, 1012, 1017,
           1022, 1024, 1013, 974, 891, 776, 647, 512, 409, 325, 256, 199, 156, 118, 84.4],
}
WF_HZ = [0.02, 0.025, 0.0315, 0.04, 0.05, 0.063, 0.08, 0.1, 0.125, 0.16, 0.2, 0.25, 0.315, 0.4,
         0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4]
WF = [24.2, 37.7, 59.7, 97.1, 157, 267, 461, 695, 895, 1006, 992, 854, 619, 384, 224, 116, 53.0,
      23.5, 9.98, 3.77, 1.55, 0.64, 0.25, 0.097]


@pytest.mark.parametrize("name", sorted(TABLE))
def test_analog_weighting_matches_the_standards_table(name):
    gain = iso2631.weighting_gain(name, NOMINAL_HZ)
    np.testing.assert_allclose(gain * 1000, TABLE[name], rtol=0.01)


def test_motion_sickness_weighting_matches_the_table():
    np.testing.assert_allclose(iso2631.weighting_gain("Wf", WF_HZ) * 1000, WF, rtol=0.01)


@pytest.mark.parametrize("name", ["Wk", "Wd", "We", "Wc"])
def test_digital_weighting_within_the_stated_error(name):
    assert iso2631.digital_error(name, 1000.0) < 0.015
    f = np.array(NOMINAL_HZ[7:])
    digital = np.abs(iso2631.digital_response(name, 1000.0, f))
    np.testing.assert_allclose(digital * 1000, np.array(TABLE[name][7:]), rtol=0.02)
    assert iso2631.digital_error("Wf", 1000.0, (0.02, 4.0)) < 0.001


def test_analog_tf_equals_the_product_of_sections():
    num, den = iso2631.analog_tf("Wk")
    s = 2j * np.pi * np.array([0.7, 6.3, 40.0])
    np.testing.assert_allclose(np.polyval(num, s) / np.polyval(den, s),
                               iso2631.analog_response("Wk", [0.7, 6.3, 40.0]), rtol=1e-12)


def test_rms_and_vdv_of_a_sinusoid_are_analytic():
    fs, amp, f, dur = 1000.0, 2.0, 6.3, 20.0
    t = np.arange(int(fs * dur)) / fs
    a = amp * np.sin(2 * math.pi * f * t)
    gain = float(iso2631.weighting_gain("Wk", f))
    steady = iso2631.weight(a, fs, "Wk")[int(5 * fs):]       # past the filter's transient
    assert iso2631.weighted_rms(steady, fs, None) == pytest.approx(gain * amp / math.sqrt(2),
                                                                   rel=0.015)
    # VDV of a sine of amplitude A over T: A (3 T / 8)^(1/4)
    assert iso2631.vdv(steady, fs, None) == pytest.approx(gain * amp * (3 * 15.0 / 8) ** 0.25,
                                                          rel=0.015)
    assert iso2631.vdv(a, fs, None) == pytest.approx(amp * (3 * dur / 8) ** 0.25, rel=1e-3)
    assert iso2631.weighted_rms(a, fs, "Wd") < 0.4 * iso2631.weighted_rms(a, fs, "Wk")


@pytest.mark.parametrize(("call", "message"), [
    (lambda: iso2631.weight(np.ones(10), 1000.0, "Wz"), "unknown name 'Wz'"),
    (lambda: iso2631.weight(np.ones(10), 150.0, "Wk"), "must exceed 200 Hz"),
    (lambda: iso2631.weight(np.array([1.0, np.nan]), 1000.0, "Wk"), "NaN"),
    (lambda: iso2631.weighting_gain("We", [-1.0]), "frequency_hz"),
    (lambda: iso2631.vdv(np.ones((2, 2)), 1000.0), "1-D"),
])
def test_bad_input_is_one_line(call, message):
    with pytest.raises(InputError, match=message) as info:
        call()
    assert "\n" not in str(info.value)
