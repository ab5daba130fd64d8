"""Controllers on known cases: notch of eq. 7.45, LQR/Kalman vs python-control, FF+PI vs scipy,
watchdog, default rules and bad design inputs."""

from __future__ import annotations

import math
from types import SimpleNamespace

import control
import numpy as np
import pytest
import scipy.signal

from design.controllers import Controller, design_controller, ffpi, lqg, rules
from seatbase.errors import InputError

FS = 1000.0


def discrete(num, den, delay=0, n=256):
    """Impulse response (taps) of a ZOH-discretised continuous transfer function + delay."""
    b, a, _ = scipy.signal.cont2discrete((num, den), 1 / FS, method="zoh")
    impulse = np.zeros(n)
    impulse[0] = 1.0
    return np.r_[np.zeros(delay), scipy.signal.lfilter(np.ravel(b), a, impulse)][:n]


S_TAPS = discrete([1.2 * 157**2], [1, 2 * 0.2 * 157, 157**2], delay=1)
P_TAPS = discrete([75**2], [1, 2 * 0.35 * 75, 75**2])


def path(taps, name="u"):
    return SimpleNamespace(taps=np.asarray(taps, float), fs_hz=FS, input=name, output="e",
                           sha256="")


def closed_loop(controller, d, s_taps, reference=None, frequency=None, switch_on=0):
    """e(n) = d(n) + sum_k s_k u(n-k) with a strictly causal FIR plant; return e, u."""
    n = d.size
    s = np.asarray(s_taps, float)
    size = s.size
    u = np.zeros(n + size)  # u[size + k] = u(k)
    e = np.zeros(n)
    freq = np.broadcast_to(np.nan if frequency is None else frequency, (n,))
    for k in range(n):
        e[k] = d[k] + float(np.dot(s[1:], u[k + 1 : size + k][::-1]))
        if k >= switch_on:
            r = None if reference is None else reference[k]
            u[size + k] = controller.step(e[k], r, freq[k])
    return e, u[size:]


def tone_db(signal, frequency_hz, start):
    seg = signal[start:]
    t = np.arange(seg.size) / FS
    return 20 * math.log10(abs(np.mean(seg * np.exp(-2j * math.pi * frequency_hz * t))) + 1e-300)


def test_closed_loop_helper_is_a_causal_fir_plant():
    u_then = []

    class Probe:
        def step(self, e, r=None, f=None):
            u_then.append(e)
            return 1.0 if len(u_then) == 1 else 0.0

    e, _ = closed_loop(Probe(), np.zeros(6), [0.0, 0.5, 0.25])
    np.testing.assert_allclose(e, [0, 0.5, 0.25, 0, 0, 0])


@pytest.mark.parametrize(("gain", "delay", "mu"), [(1.0, 0, 0.02), (0.8, 2, 0.01)])
def test_narrowband_notch_matches_eq_7_45(gain, delay, mu):
    """FXLMS from d to e is the notch H(z) of eq. 7.45 (S of the thesis = gain z^-delay; the
    loop adds the converter's one-sample delay, which the kernel's S_hat taps include)."""
    f0 = 50.0
    w0 = 2 * math.pi * f0 / FS
    taps = np.zeros(delay + 2)
    taps[delay + 1] = gain
    ctrl = design_controller("fxlms", path(taps), frequencies_hz=[f0], step_size=mu,
                             leakage=0.0)
    for _ in range(50):  # fill the filtered-reference history (error 0: no adaptation)
        ctrl.step(0.0)
    n = 400
    d = np.zeros(n)
    d[0] = 1.0
    e, _ = closed_loop(ctrl, d, taps)
    a_s, phi_s = gain, -w0 * delay
    beta = mu * a_s
    c = math.cos(w0)
    den = np.zeros(delay + 3)
    den[:3] = [1.0, -2 * c, 1.0]
    den[delay + 1] += beta * gain * math.cos(w0 - phi_s)
    den[delay + 2] += -beta * gain * math.cos(phi_s)
    expected = scipy.signal.lfilter([1.0, -2 * c, 1.0], den, d)
    np.testing.assert_allclose(e, expected, atol=1e-12)


def test_fxlms_cancels_thesis_sim_tones_offline_and_online():
    n = 20000
    t = np.arange(n) / FS
    x = 0.8 * np.sin(2 * np.pi * 4 * t) + 0.6 * np.sin(2 * np.pi * 8 * t) + 0.4 * np.sin(
        2 * np.pi * 12 * t)
    d = scipy.signal.lfilter(P_TAPS, [1.0], x)
    for kind in ("fxlms", "fxlms-online"):
        ctrl = design_controller(kind, path(S_TAPS), frequencies_hz=[4, 8, 12])
        e, u = closed_loop(ctrl, d, S_TAPS, switch_on=1000)
        for f in (4, 8, 12):
            att = tone_db(d, f, 12000) - tone_db(e, f, 12000)
            assert att > 40.0, (kind, f, att)
        assert ctrl.watchdog_events == 0
        assert np.max(np.abs(u)) <= 1116.0


def test_harmonics_mode_tracks_a_moving_fundamental_phase_continuously():
    ctrl = design_controller("fxlms", path(S_TAPS), harmonics=[1, 2], fundamental_hz=5.0)
    n = 16000
    f0 = np.where(np.arange(n) < 8000, 5.0, 6.0)
    phase = np.cumsum(f0) / FS
    d = np.sin(2 * np.pi * phase) + 0.5 * np.sin(4 * np.pi * phase + 1.0)
    e, _ = closed_loop(ctrl, d, S_TAPS, frequency=f0)
    assert np.std(e[14000:]) < 0.05 * np.std(d[14000:])
    assert ctrl.watchdog_events == 0


def test_watchdog_nan_error_and_divergence_are_counted_and_output_stays_limited():
    ctrl = design_controller("fxlms", path(S_TAPS), frequencies_hz=[6.0], command_limit=5.0,
                             error_limit=50.0)
    assert math.isfinite(ctrl.step(math.nan)) and ctrl.watchdog_events == 1
    assert ctrl.step(1e9) == 0.0 and ctrl.watchdog_events == 2
    ctrl.reset()
    assert ctrl.watchdog_events == 0
    doc = ctrl.config
    doc["coefficients"]["step_sizes"] = [50.0]  # normalised step far beyond eq. 7.21 (< 2)
    doc["coefficients"]["step_normalized"] = False
    doc["limits"]["weight_limit"] = 20.0
    with pytest.raises(InputError, match=r"step_sizes.*7\.21"):
        Controller(doc)
    doc["coefficients"]["step_sizes"] = [0.999 * rules.narrowband_bound(S_TAPS, FS, [6.0])[0]]
    wild = Controller(doc)
    n = 6000
    d = np.sin(2 * np.pi * 6 * np.arange(n) / FS)
    _, u = closed_loop(wild, d, S_TAPS)
    assert wild.watchdog_events > 0
    assert np.all(np.isfinite(u)) and np.max(np.abs(u)) <= 5.0
    assert np.all(np.abs(wild.weights) <= 20.0)


def test_anti_windup_bounds_the_weights_of_a_saturated_notch():
    # the tone needs |u| ~ 0.8 but the actuator gives 0.2: without anti-windup the weights
    # grow to the weight limit (2.0) and the watchdog resets them over and over (21 events)
    ctrl = design_controller("fxlms", path(S_TAPS), frequencies_hz=[6.0], command_limit=0.2)
    n = 20000
    d = np.sin(2 * np.pi * 6 * np.arange(n) / FS)
    _, u = closed_loop(ctrl, d, S_TAPS)
    assert np.mean(np.abs(u) >= 0.999 * 0.2) > 0.5
    assert ctrl.watchdog_events == 0
    assert np.hypot(*ctrl.weights[:2]) < 0.8


def test_watchdog_shrink_leaks_instead_of_resetting():
    ctrl = design_controller("fxlms", path(S_TAPS), frequencies_hz=[6.0], watchdog_shrink=0.5)
    lo, _ = ctrl.weights_range
    ctrl.state[lo] = 4.0
    ctrl.step(math.inf)
    assert ctrl.state[lo] == pytest.approx(2.0, rel=1e-12) and ctrl.watchdog_events == 1


def test_default_rule_steps_are_inside_the_eq_7_21_bound():
    f = np.array([4.0, 6.0, 8.0, 12.0])
    mu = rules.narrowband_default_steps(S_TAPS, FS, f, rules.DEFAULT_TIME_CONSTANT_S)
    assert np.all(mu < rules.narrowband_bound(S_TAPS, FS, f))
    gain = rules.secondary_gain(S_TAPS, FS, f)
    np.testing.assert_allclose(mu * gain**2, 2 / (rules.DEFAULT_TIME_CONSTANT_S * FS))
    ctrl = design_controller("fxlms", path(S_TAPS), frequencies_hz=f,
                             step_size="table-8.1-offline")
    np.testing.assert_allclose(ctrl.config["coefficients"]["step_sizes"], [5e-3, 5e-3, 1e-4, 2e-4])


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"frequencies_hz": [6.0], "step_size": 10.0}, "step_size"),
        ({"frequencies_hz": [600.0]}, "frequencies_hz"),
        ({"frequencies_hz": [500.0]}, "frequencies_hz"),
        ({"frequencies_hz": [-1.0]}, "frequencies_hz"),
        ({"frequencies_hz": [6.0], "step_size": "table-9.9"}, "step_size"),
        ({"frequencies_hz": [7.0], "step_size": "table-8.1-offline"}, "step_size"),
        ({"frequencies_hz": [6.0], "harmonics": [1]}, "frequencies_hz"),
        ({"harmonics": [1, 2], "fundamental_hz": 300.0}, "harmonics"),
    ],
)
def test_bad_design_inputs_are_one_line_errors_naming_the_field(kwargs, field):
    with pytest.raises(InputError) as info:
        design_controller("fxlms", path(S_TAPS), **kwargs)
    assert field in str(info.value) and "\n" not in str(info.value)


def test_secondary_without_taps_or_gain_is_refused():
    with pytest.raises(InputError, match=r"secondary.*no taps"):
        design_controller("fxlms", path([]), frequencies_hz=[6.0])
    notch = np.zeros(64)
    notch[[1, 2, 3]] = [1.0, -2 * math.cos(2 * math.pi * 50 / FS), 1.0]  # zero at 50 Hz
    with pytest.raises(InputError, match=r"frequencies_hz.*no gain at 50 Hz"):
        design_controller("fxlms", path(notch), frequencies_hz=[50.0])
    with pytest.raises(InputError, match="controller"):
        design_controller("magic", path(S_TAPS), frequencies_hz=[6.0])


# ------------------------------------------------------------------------------ LQG
def test_kalman_filter_gain_scalar_closed_form():
    a, q, r = 0.9, 0.3, 2.0
    m, p = lqg.kalman_filter_gain(np.array([[a]]), np.array([1.0]), np.array([[q]]), r)
    k = r - a * a * r - q
    p_exact = (-k + math.sqrt(k * k + 4 * q * r)) / 2
    assert p[0, 0] == pytest.approx(p_exact, rel=1e-12)
    assert m[0] == pytest.approx(p_exact / (p_exact + r), rel=1e-12)


def test_lqg_gains_match_python_control():
    ctrl = design_controller("lqg", path(S_TAPS), frequencies_hz=[6.0, 12.0])
    co = ctrl.config["coefficients"]
    a, b, c = (np.asarray(co[k]) for k in ("A", "B", "C"))
    n = a.shape[0]
    q = np.zeros((n, n))
    n_p = co["plant_order"]
    q[n_p:, n_p:] = np.eye(n - n_p) * co["weights"]["kalman_q_disturbance"]
    l_ctl, _, _ = control.dlqe(a, np.eye(n), c.reshape(1, -1), q, [[co["weights"]["kalman_r"]]])
    np.testing.assert_allclose(np.ravel(l_ctl), co["L"], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(a @ np.asarray(co["M"]), co["L"], rtol=1e-12)
    a_lqr = a.copy()
    a_lqr[n_p:, n_p:] = lqg.oscillators([6.0, 12.0], FS, lqg.LQR_DAMPING)
    k_ctl, _, _ = control.dlqr(a_lqr, b.reshape(-1, 1), np.outer(c, c), [[co["weights"]["lqr_r"]]])
    np.testing.assert_allclose(np.ravel(k_ctl), co["K"], rtol=1e-6, atol=1e-10)
    assert ctrl.config["design"]["era_relative_error"] < 1e-3


def test_lqg_cancels_its_design_tone():
    n = 12000
    d = np.sin(2 * np.pi * 6 * np.arange(n) / FS)
    ctrl = design_controller("lqg", path(S_TAPS), frequencies_hz=[6.0])
    e, _ = closed_loop(ctrl, d, S_TAPS, switch_on=500)
    assert tone_db(d, 6, 8000) - tone_db(e, 6, 8000) > 40.0
    assert ctrl.watchdog_events == 0


# ------------------------------------------------------------------------------ FF+PI
def test_ffpi_lead_lag_matches_scipy_and_the_design_target():
    ctrl = design_controller("ffpi", path(S_TAPS), path(P_TAPS, "base"), frequencies_hz=[6.0])
    co = ctrl.config["coefficients"]
    k, tz, tp = co["lead_lag"]["gain"], co["lead_lag"]["zero"], co["lead_lag"]["pole"]
    b, a = [k, -k * tz], [1.0, -tp]
    _, h = scipy.signal.freqz(b, a, worN=[6.0], fs=FS)
    s6 = np.sum(S_TAPS * np.exp(-2j * np.pi * 6 * np.arange(S_TAPS.size) / FS))
    p6 = np.sum(P_TAPS * np.exp(-2j * np.pi * 6 * np.arange(P_TAPS.size) / FS))
    assert h[0] == pytest.approx(-p6 / s6, rel=1e-9)
    doc = ctrl.config
    doc["coefficients"]["pi"] = {"kp": 0.0, "ki": 0.0}
    ff_only = Controller(doc)
    x = np.random.default_rng(1).standard_normal(500) * 1e-3
    out = np.array([ff_only.step(0.0, xi) for xi in x])
    np.testing.assert_allclose(out, scipy.signal.lfilter(b, a, x), rtol=1e-12, atol=1e-15)
    assert ffpi.pi_loop_stable(S_TAPS, co["pi"]["kp"], co["pi"]["ki"])


def test_ffpi_cancels_a_single_tone_but_not_harmonics():
    n = 12000
    t = np.arange(n) / FS
    ctrl = design_controller("ffpi", path(S_TAPS), path(P_TAPS, "base"), frequencies_hz=[6.0])
    x = np.sin(2 * np.pi * 6 * t)
    d = scipy.signal.lfilter(P_TAPS, [1.0], x)
    e, _ = closed_loop(ctrl, d, S_TAPS, reference=x)
    assert tone_db(d, 6, 6000) - tone_db(e, 6, 6000) > 20.0
    ctrl.reset()
    x = np.sin(2 * np.pi * 4 * t) + np.sin(2 * np.pi * 12 * t)
    d = scipy.signal.lfilter(P_TAPS, [1.0], x)
    e, _ = closed_loop(ctrl, d, S_TAPS, reference=x)
    assert tone_db(d, 12, 6000) - tone_db(e, 12, 6000) < 10.0


def test_ffpi_table_6_2_and_bad_settings():
    ctrl = design_controller("ffpi", path(S_TAPS), frequencies_hz=[4.0], settings="table-6.2")
    co = ctrl.config["coefficients"]
    assert (co["lead_lag"]["zero"], co["lead_lag"]["pole"], co["lead_lag"]["gain"]) == (
        0.995, 0.001, 3400.0)
    with pytest.raises(InputError, match="primary"):
        design_controller("ffpi", path(S_TAPS), frequencies_hz=[6.0])
    with pytest.raises(InputError, match=r"Table 6\.2 has no row"):
        design_controller("ffpi", path(S_TAPS), frequencies_hz=[5.0], settings="table-6.2")


def test_broadband_fxlms_reduces_a_multitone_disturbance():
    n = 20000
    t = np.arange(n) / FS
    x = np.sin(2 * np.pi * 4 * t) + 0.6 * np.sin(2 * np.pi * 9 * t)
    d = scipy.signal.lfilter(P_TAPS, [1.0], x)
    ctrl = design_controller("fxlms-broadband", path(S_TAPS), path(P_TAPS, "base"),
                             filter_taps=64)
    e, _ = closed_loop(ctrl, d, S_TAPS, reference=x)
    for f in (4, 9):
        assert tone_db(d, f, 14000) - tone_db(e, f, 14000) > 10.0
    assert ctrl.watchdog_events == 0
    assert math.isfinite(ctrl.step(0.0, math.nan)) and ctrl.watchdog_events == 1


def test_online_watchdog_restores_a_corrupted_s_hat_and_noise_is_reproducible():
    from design.controllers import online

    ctrl = design_controller("fxlms-online", path(S_TAPS), frequencies_hz=[6.0])
    first = [ctrl.step(0.0) for _ in range(300)]
    lo, hi = online.shat_range(ctrl.params)
    np.testing.assert_array_equal(ctrl.state[lo:hi].size, S_TAPS.size)
    ctrl.state[lo + 3] = math.nan
    # S_hat is checked when its FBLMS block completes: within one block (L samples)
    during = [ctrl.step(0.0) for _ in range(S_TAPS.size)]
    assert ctrl.watchdog_events == 1 and all(math.isfinite(u) for u in during)
    assert np.all(np.isfinite(ctrl.state[lo:hi]))
    ctrl.reset()
    again = [ctrl.step(0.0) for _ in range(300)]
    assert first == again and ctrl.watchdog_events == 0
    half_width = math.sqrt(3 * ctrl.config["coefficients"]["online"]["aux_noise_variance"])
    assert max(abs(v) for v in first) <= half_width
    assert np.var(first) == pytest.approx(half_width**2 / 3, rel=0.25)
