"""Benchmark metrics: the Wk filter, VDV of a sine, tone attenuation."""

import numpy as np
import pytest
import scipy.signal

from design import metrics
from sysid import iso2631


def test_comfort_filter_is_the_comfort_modules_weighting():
    x = np.random.default_rng(1).standard_normal(3000)
    for name in ("Wk", "We"):
        np.testing.assert_array_equal(metrics.comfort_filter(x, 1000.0, name),
                                      iso2631.weight(x, 1000.0, name))


def test_sensor_weighting_by_axis_suffix():
    assert iso2631.sensor_weighting("seat_pan_pitch") == "We"
    assert iso2631.sensor_weighting("base_pitch") == "We"
    assert iso2631.sensor_weighting("seat_pan_fore_aft") == "Wd"
    for vertical in ("seat_pan", "seat_pan_heave", "seat_pan_front", "head", "error"):
        assert iso2631.sensor_weighting(vertical) == "Wk"


def test_vdv_of_sine():
    fs, amp, dur = 1000.0, 2.0, 10.0
    t = np.arange(int(fs * dur)) / fs
    a = amp * np.sin(2 * np.pi * 5 * t)
    assert metrics.vdv(a, fs) == pytest.approx(amp * (3 * dur / 8) ** 0.25, rel=1e-3)
    assert metrics.rms(a) == pytest.approx(amp / np.sqrt(2), rel=1e-3)


def test_attenuation_of_synthetic_tones():
    fs = 1000.0
    t = np.arange(5000) / fs
    rng = np.random.default_rng(0)
    off = np.sin(2 * np.pi * 6 * t) + 0.5 * np.sin(2 * np.pi * 12 * t)
    on = 0.01 * np.sin(2 * np.pi * 6 * t + 1) + 0.5 * np.sin(2 * np.pi * 12 * t)
    on = on + 1e-3 * rng.standard_normal(t.size)
    assert metrics.attenuation_db(off, on, fs, 6.0) == pytest.approx(40.0, abs=0.5)
    assert metrics.attenuation_db(off, on, fs, 12.0) == pytest.approx(0.0, abs=0.1)


def test_settling_time():
    t = np.arange(10.0)
    att = np.array([0, 5, 10, 19, 21, 16, 19, 20, 20, 20.0])
    assert metrics.settling_time(t, att, 20.0, median_s=0) == 6.0


def test_settling_time_ignores_single_window_scatter_but_not_a_real_drop():
    t = np.arange(0.0, 30.0, 0.25)
    converged = np.where(t < 3.0, 20 * t, 70.0)
    scatter = converged + np.where(np.arange(t.size) % 9 == 0, -5.0, 0.0)
    assert metrics.settling_time(t, scatter, 70.0, median_s=0) > 25.0
    assert metrics.settling_time(t, scatter, 70.0) == pytest.approx(3.0, abs=0.5)
    dropped = np.where((t > 12) & (t < 16), 50.0, scatter)
    assert metrics.settling_time(t, dropped, 70.0) >= 16.0


def test_attenuation_track_equals_windowed_tone_fits():
    rng = np.random.default_rng(4)
    fs = 1000.0
    t = np.arange(6000) / fs
    off = np.sin(2 * np.pi * 6 * t) + 0.4 * np.sin(2 * np.pi * 12 * t)
    off = off + 0.05 * rng.standard_normal(t.size)
    on = off * np.exp(-t) + 0.01 * rng.standard_normal(t.size)
    ends, track = metrics.attenuation_track(off, on, fs, [6.0, 12.0])
    for i in (0, 7, ends.size - 1):
        e = round(ends[i] * fs)
        p = [sum(metrics.tone_amplitude(x[e - 1000:e], fs, f) ** 2 for f in (6.0, 12.0))
             for x in (off, on)]
        assert track[i] == pytest.approx(10 * np.log10(p[0] / p[1]), abs=1e-9)



@pytest.mark.parametrize("tau_s", [1.0, 2.5, 5.0])
def test_adaptation_time_reads_the_convergence_through_a_wandering_level(tau_s):
    """A residual power decaying with time constant tau/2 to a 25 dB floor whose level wanders
    (AR(1), 1.5-s correlation, 3.5 dB r.m.s., as the table's wander moves the notch): over 20
    records the median period is tau/2 ln((1 - q_inf)/(q_inf (10^0.3 - 1))) within 15 %, while
    "stays within 3 dB" reads the wander (over 15 s whatever tau)."""
    t = np.arange(1.0, 40.0, 0.25)
    q_inf = 10 ** -2.5
    q = q_inf + (1 - q_inf) * np.exp(-t / (tau_s / 2))
    a = np.exp(-0.25 / 1.5)
    periods, stays = [], []
    for seed in range(20):
        noise = np.random.default_rng(seed).standard_normal(t.size)
        att = -10 * np.log10(q) + 3.5 * scipy.signal.lfilter([np.sqrt(1 - a * a)], [1, -a], noise)
        final = float(np.median(att[t >= 30.0]))
        periods.append(metrics.adaptation_time_s(t, att, final))
        stays.append(metrics.settling_time(t, att, final))
    expected = tau_s / 2 * np.log((1 - q_inf) / (q_inf * (10 ** 0.3 - 1)))
    assert np.median(periods) == pytest.approx(expected, rel=0.15)
    assert np.median(stays) > 15.0


def test_adaptation_time_of_a_track_that_never_gets_there_is_its_end():
    t = np.arange(1.0, 40.0, 0.25)
    assert metrics.adaptation_time_s(t, 0.3 * t, 20.0) == pytest.approx(t[-1])
    assert metrics.adaptation_time_s(t, np.full(t.size, 20.0), 20.0) == t[0]
