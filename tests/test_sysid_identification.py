"""Known-answer identification, spectra against scipy.signal, excitation, reproduction."""

import numpy as np
import pytest
from scipy import signal

from seatbase.errors import InputError
from sysid import excitation, fir, modal, reproduce, spectra


def _noisy(y0, snr_db, rng):
    return y0 + rng.normal(size=y0.size) * np.std(y0) * 10 ** (-snr_db / 20)


def test_modal_recovers_two_modes_at_30_db():
    fs = 1000.0
    f_true, z_true, g_true = np.array([8.0, 25.0]), np.array([0.15, 0.2]), np.array([1.0, 0.6])
    h = modal.modal_taps(f_true, z_true, g_true, 0.002, fs, 3000)
    rng = np.random.default_rng(2)
    u = rng.normal(size=30_000)
    y = _noisy(signal.lfilter(h, 1, u), 30, rng)
    res = modal.identify_modal(u, y, fs, 2)
    assert np.all(np.abs(res.frequency_hz / f_true - 1) < 0.01)
    assert np.all(np.abs(res.damping / z_true - 1) < 0.10)
    assert res.fit_percent > 90.0  # 30 dB SNR caps the held-out fit near 96.8 %
    assert res.taps.size > 500 and np.all(np.isfinite(res.taps))


def test_regularized_fir_beats_least_squares_with_2_s():
    fs = 1000.0
    b, a = reproduce.thesis_secondary_path(fs)
    rng = np.random.default_rng(1)
    u = rng.normal(size=4000)
    y0 = signal.lfilter(b, a, u)
    y = _noisy(y0, 10, rng)
    fits = {}
    for reg in (False, True):
        w = fir.identify_fir(u[:2000], y[:2000], 200, regularized=reg)
        fits[reg] = fir.fit_percent(y0[2000:], signal.lfilter(w, 1, u)[2000:])
    assert fits[True] > fits[False] + 2.0


def test_tc_factor_reproduces_kernel():
    d = fir._tc_scales(20, 0.7, 0.9)
    upper = np.triu(np.ones((20, 20)))
    np.testing.assert_allclose(upper @ np.diag(d**2) @ upper.T, fir.tc_kernel(20, 0.7, 0.9))


def test_spectra_agree_with_scipy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=20_000)
    y = signal.lfilter([0.5, 0.3], [1, -0.4], x) + 0.02 * rng.normal(size=x.size)
    est = spectra.frf_estimates(x, y, 1000.0, segment_s=1.0)
    kw = {"fs": 1000.0, "nperseg": 1000, "noverlap": 500, "detrend": "linear"}
    np.testing.assert_allclose(est.psd_input, signal.welch(x, **kw)[1])
    np.testing.assert_allclose(est.coherence, signal.coherence(x, y, **kw)[1])
    np.testing.assert_allclose(est.h1, signal.csd(x, y, **kw)[1] / signal.welch(x, **kw)[1])
    _, h_true = signal.freqz([0.5, 0.3], [1, -0.4], worN=est.frequency_hz[1:], fs=1000.0)
    assert np.median(np.abs(est.h1[1:] / h_true - 1)) < 0.02
    assert np.all(np.abs(est.h2[1:]) >= np.abs(est.h1[1:]) * 0.999)  # H2 >= H1 with noise


def test_stepped_sine_fit_and_amplitude_summary():
    sig = excitation.excitation_b(4.0, [1.0, 2.0], duration_s=3.0)
    x = sig.channels["base_accel"]
    # a linear "seat": gain 1.5, 30 degrees lag at 4 Hz
    t = np.arange(x.size) / 1000.0
    y = 1.5 * np.interp(t - 30 / 360 / 4.0, t, x)
    st = spectra.stepped_sine_transmissibility(x, y, 1000.0, sig.channels["frequency_hz"],
                                               sig.channels["amplitude_mm"])
    np.testing.assert_allclose(st.magnitude, 1.5, rtol=1e-3)
    np.testing.assert_allclose(st.phase_deg, -30.0, atol=0.2)
    summary = spectra.amplitude_dependence(st)
    assert summary[0]["spread_percent"] < 0.1


def test_excitation_peak_and_limits():
    assert excitation.peak_acceleration_g(5.0, 14.0) == pytest.approx(3.94, abs=0.01)  # Table 4.2
    sig = excitation.excitation_a(1.0, [5.0], duration_s=4.0)
    assert np.max(np.abs(sig.channels["base_accel"])) / 9.81 == pytest.approx(
        sig.peak_acceleration_g, rel=0.01)
    with pytest.raises(InputError, match="max-accel-g"):
        excitation.excitation_a(5.0, [20.0], duration_s=1.0, max_accel_g=5.0)
    with pytest.raises(InputError, match="stroke"):
        excitation.excitation_b(2.0, [12.0], duration_s=1.0)


def test_reproduction_meets_section_7_6_figures():
    res = reproduce.online_identification(duration_s=200.0)
    rec = {(r["method"], r["mode"]): r for r in res.records}
    assert rec[("lms", "offline")]["misalignment_db"] < -20
    assert rec[("fblms", "offline")]["misalignment_db"] < -20
    gap = rec[("lms", "online")]["misalignment_db"] - rec[("fblms", "online")]["misalignment_db"]
    assert gap >= 10.0
    assert rec[("fblms", "online")]["max_phase_error_deg"] < 90.0
