"""Parametric (modal) path identification with CasADi/IPOPT.

Model: H(s) = sum_k g_k w_k^2 / (s^2 + 2 z_k w_k s + w_k^2) e^(-s tau), w_k = 2 pi f_k, driven
through the zero-order hold of the sampled input. Bounds: f_k inside the fit band and in
increasing order, 0.005 <= z_k <= 0.95 (positive damping, under-damped modes), 0 <= tau <=
``max_delay_s``. The discrete FIR equivalent is exact for the held input:
h[n] = S(nT - tau) - S((n-1)T - tau), S the step response of H (closed form).

Two stages, both IPOPT with exact (automatic) derivatives:
1. Frequency domain: the Welch H1 estimate of the estimation part of the record is fitted with
   the complex residual weighted by its inverse variance, gamma^2 / ((1 - gamma^2) |H1|^2)
   (coherence gamma^2, bins with gamma^2 >= 0.3 in the band). The ZOH appears as
   sinc(w T / 2) e^(-j w T / 2). Starts: the K largest peaks of |H1|, gains by linear least
   squares, a few damping guesses; the best optimum is kept.
2. Time domain: the output error ||y - h * u||^2 of the FIR equivalent (length: decay of the
   stage-1 envelope to 1e-3, at most ``OE_MAX_TAPS``; IPOPT with exact gradients and a
   limited-memory Hessian, which keeps the set-up time small) over the estimation part,
   written as h^T R h - 2 b^T h + y^T y with R = Phi^T Phi and b = Phi^T y computed once
   (numba, O(N L)), so each IPOPT iteration costs O(L^2) whatever the record length.
The last ``holdout_fraction`` of the record is never used for fitting; ``fit_percent`` is the
output fit 100 (1 - ||y - y_hat|| / ||y - mean y||) on it. Standard uncertainties of stage 2:
the residual is Phi h(x) - y, so the Gauss-Newton information is H^T R H (H = dh/dx, exact by
CasADi), and cov x = s^2 (H^T R H)^-1 with s^2 = ||y - Phi h||^2 / (rows - parameters). They
ignore the FIR truncation, which biases a lightly damped mode's damping (the default
``modal`` method has no truncation).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy import signal

from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid.fir import fit_percent
from sysid.spectra import frf_estimates

DAMPING_BOUNDS = (0.005, 0.95)
MAX_TAPS = 4096
OE_MAX_TAPS = 1500
_IPOPT = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.max_iter": 300,
          "ipopt.tol": 1e-10}


@dataclass(frozen=True)
class ModalResult:
    """Modal fit: per-mode ``frequency_hz``, ``damping``, ``gain``; ``delay_s``; FIR ``taps``.

    ``fit_percent`` is on the held-out part; ``frf_cost`` / ``output_error`` are the stage-1
    and stage-2 objective values (the latter normalised by y^T y); ``frequency_std_hz``,
    ``damping_std``, ``gain_std`` the standard uncertainties of stage 2 (module docstring).
    """

    frequency_hz: np.ndarray
    damping: np.ndarray
    gain: np.ndarray
    delay_s: float
    taps: np.ndarray
    fs_hz: float
    fit_percent: float
    frf_cost: float
    output_error: float
    frequency_std_hz: np.ndarray
    damping_std: np.ndarray
    gain_std: np.ndarray


def _step(t, w, z, g, lib):
    wd = w * lib.sqrt(1 - z * z)
    decay = lib.exp(-z * w * t)
    return g * (1 - decay * (lib.cos(wd * t) + z / lib.sqrt(1 - z * z) * lib.sin(wd * t)))


def modal_taps(frequency_hz, damping, gain, delay_s, fs_hz, n_taps) -> np.ndarray:
    """Exact ZOH-sampled impulse response (FIR taps) of the modal model."""
    t = np.arange(n_taps) / fs_hz - delay_s
    h = np.zeros(n_taps)
    for f, z, g in zip(frequency_hz, damping, gain, strict=True):
        w = 2 * np.pi * f
        s_now = np.where(t > 0, _step(np.maximum(t, 0), w, z, g, np), 0.0)
        t1 = t - 1 / fs_hz
        s_before = np.where(t1 > 0, _step(np.maximum(t1, 0), w, z, g, np), 0.0)
        h += s_now - s_before
    return h


def modal_frequency_response(frequency_hz, damping, gain, delay_s, f_eval_hz, fs_hz):
    """Continuous modal response at ``f_eval_hz`` with the ZOH's sinc and half-sample delay."""
    w = 2 * np.pi * np.asarray(f_eval_hz, float)
    s = 1j * w
    h = np.zeros_like(s)
    for f, z, g in zip(frequency_hz, damping, gain, strict=True):
        wk = 2 * np.pi * f
        h = h + g * wk**2 / (s**2 + 2 * z * wk * s + wk**2)
    half = w / (2 * fs_hz)
    return h * np.sinc(half / np.pi) * np.exp(-s * (delay_s + 0.5 / fs_hz))


def taps_needed(frequency_hz, damping, delay_s, fs_hz, decay: float = 1e-5) -> int:
    """FIR length covering the delay and the decay of the slowest mode's envelope to ``decay``."""
    slowest = np.min(np.asarray(damping) * 2 * np.pi * np.asarray(frequency_hz))
    return int(min(MAX_TAPS, np.ceil((delay_s - np.log(decay) / slowest) * fs_hz) + 2))


@cached_kernel()
def _gram(u, y, taps):
    """R = Phi^T Phi and b = Phi^T y for rows n = taps-1 .. N-1 of the FIR regressor."""
    n = u.size
    r = np.zeros((taps, taps))
    b = np.zeros(taps)
    for j in range(taps):
        acc = 0.0
        accb = 0.0
        for m in range(taps - 1, n):
            acc += u[m] * u[m - j]
            accb += u[m - j] * y[m]
        r[0, j] = acc
        b[j] = accb
    # R[i+1, j+1] = R[i, j] + u[L-2-i] u[L-2-j] - u[N-1-i] u[N-1-j]
    for k in range(taps):
        val = r[0, k]
        for i in range(taps - 1 - k):
            val += u[taps - 2 - i] * u[taps - 2 - i - k] - u[n - 1 - i] * u[n - 1 - i - k]
            r[i + 1, i + 1 + k] = val
    for i in range(taps):
        for j in range(i):
            r[i, j] = r[j, i]
    return r, b


def _initial_frequencies(f, mag, modes, band):
    sel = (f >= band[0]) & (f <= band[1])
    fb, mb = f[sel], mag[sel]
    peaks, _ = signal.find_peaks(mb)
    order = peaks[np.argsort(mb[peaks])[::-1]] if peaks.size else np.array([], int)
    chosen = sorted(fb[order[:modes]].tolist())
    while len(chosen) < modes:
        spread = np.geomspace(band[0], band[1], modes + 2)
        chosen = sorted([*chosen, float(spread[len(chosen) + 1])])
    return np.array(chosen)


def _frf_stage(f, h, weight, modes, band, fs_hz, max_delay_s):
    """Stage 1: weighted complex FRF fit; returns (freq, damp, gain, delay, cost)."""
    w = 2 * np.pi * f
    x = ca.SX.sym("x", 3 * modes + 1)
    fk, zk, gk, tau_ms = x[:modes], x[modes : 2 * modes], x[2 * modes : 3 * modes], x[-1]
    zoh = np.sinc(w / (2 * fs_hz) / np.pi)
    re = ca.SX.zeros(f.size)
    im = ca.SX.zeros(f.size)
    for k in range(modes):
        wk = 2 * np.pi * fk[k]
        a = wk**2 - w**2
        b = 2 * zk[k] * wk * w
        den = a**2 + b**2
        re += gk[k] * wk**2 * a / den
        im += -gk[k] * wk**2 * b / den
    phase = -w * (tau_ms / 1000 + 0.5 / fs_hz)
    mre = zoh * (re * ca.cos(phase) - im * ca.sin(phase))
    mim = zoh * (re * ca.sin(phase) + im * ca.cos(phase))
    cost = ca.sum1(weight * ((mre - h.real) ** 2 + (mim - h.imag) ** 2))
    g_order = ca.vertcat(*[fk[k + 1] - fk[k] for k in range(modes - 1)]) if modes > 1 else ca.SX()
    solver = ca.nlpsol("frf", "ipopt", {"x": x, "f": cost, "g": g_order}, _IPOPT)
    lbx = [band[0]] * modes + [DAMPING_BOUNDS[0]] * modes + [-ca.inf] * modes + [0.0]
    ubx = [band[1]] * modes + [DAMPING_BOUNDS[1]] * modes + [ca.inf] * modes + [max_delay_s * 1e3]
    f0 = _initial_frequencies(f, np.abs(h), modes, band)
    best = None
    for z0 in (0.05, 0.15, 0.4):
        basis = modal_basis(f0, np.full(modes, z0), f, fs_hz)
        g0 = np.linalg.lstsq(
            np.vstack([(np.sqrt(weight)[:, None] * basis).real,
                       (np.sqrt(weight)[:, None] * basis).imag]),
            np.r_[np.sqrt(weight) * h.real, np.sqrt(weight) * h.imag], rcond=None)[0]
        sol = solver(x0=np.r_[f0, np.full(modes, z0), g0, 0.0], lbx=lbx, ubx=ubx,
                     lbg=0.0, ubg=ca.inf)
        value = float(sol["f"])
        if best is None or value < best[1]:
            best = (np.asarray(sol["x"]).ravel(), value)
    xs, value = best
    return xs[:modes], xs[modes : 2 * modes], xs[2 * modes : 3 * modes], xs[-1] / 1000, value


def modal_basis(frequency_hz, damping, f_eval_hz, fs_hz) -> np.ndarray:
    """Columns: response of each unit-gain mode (with ZOH, no delay) at ``f_eval_hz``."""
    return np.column_stack([
        modal_frequency_response([fk], [zk], [1.0], 0.0, f_eval_hz, fs_hz)
        for fk, zk in zip(frequency_hz, damping, strict=True)
    ])


def _time_stage(u, y, fs_hz, start, band, max_delay_s, n_taps):
    """Stage 2: output-error refinement from the stage-1 parameters ``start``."""
    modes = len(start[0])
    r, b = _gram(u, y, n_taps)
    yy = float(y[n_taps - 1 :] @ y[n_taps - 1 :])
    x = ca.SX.sym("x", 3 * modes + 1)
    fk, zk, gk, tau = x[:modes], x[modes : 2 * modes], x[2 * modes : 3 * modes], x[-1] / 1000
    t = ca.DM(np.arange(n_taps) / fs_hz)
    h = ca.SX.zeros(n_taps)
    for k in range(modes):
        wk = 2 * np.pi * fk[k]
        s_now = _step(ca.fmax(t - tau, 0), wk, zk[k], gk[k], ca)
        s_prev = _step(ca.fmax(t - tau - 1 / fs_hz, 0), wk, zk[k], gk[k], ca)
        h += ca.if_else(t - tau > 0, s_now, 0) - ca.if_else(t - tau - 1 / fs_hz > 0, s_prev, 0)
    hfun = ca.Function("h", [x], [h])
    xm = ca.MX.sym("x", 3 * modes + 1)
    hm = hfun(xm)
    cost = (ca.dot(hm, ca.mtimes(ca.DM(r), hm)) - 2 * ca.dot(ca.DM(b), hm) + yy) / yy
    g_order = ca.vertcat(*[xm[k + 1] - xm[k] for k in range(modes - 1)]) if modes > 1 else ca.MX()
    opts = dict(_IPOPT)
    opts["ipopt.hessian_approximation"] = "limited-memory"
    opts["ipopt.tol"] = 1e-8
    solver = ca.nlpsol("oe", "ipopt", {"x": xm, "f": cost, "g": g_order}, opts)
    lbx = [band[0]] * modes + [DAMPING_BOUNDS[0]] * modes + [-ca.inf] * modes + [0.0]
    ubx = [band[1]] * modes + [DAMPING_BOUNDS[1]] * modes + [ca.inf] * modes + [max_delay_s * 1e3]
    x0 = np.r_[start[0], start[1], start[2], start[3] * 1000]
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0.0, ubg=ca.inf)
    xs = np.asarray(sol["x"]).ravel()
    fk, zk, gk = xs[:modes], xs[modes : 2 * modes], xs[2 * modes : 3 * modes]
    # Gauss-Newton covariance: residual Phi h - y, Jacobian Phi dh/dx, so J^T J = H^T R H
    jh = np.asarray(ca.Function("oe_jacobian", [x], [ca.jacobian(h, x)])(xs))
    rows = u.size - n_taps + 1
    s2 = max(float(sol["f"]), 0.0) * yy / max(rows - xs.size, 1)
    std = np.sqrt(np.maximum(np.diag(s2 * np.linalg.pinv(jh.T @ r @ jh)), 0.0))
    return (fk, zk, gk, xs[-1] / 1000, float(sol["f"]), std[:modes], std[modes : 2 * modes],
            std[2 * modes : 3 * modes])


def identify_modal(
    u: np.ndarray,
    y: np.ndarray,
    fs_hz: float,
    modes: int = 2,
    n_taps: int | None = None,
    band_hz: tuple[float, float] | None = None,
    max_delay_s: float = 0.05,
    holdout_fraction: float = 0.3,
    segment_s: float | None = None,
) -> ModalResult:
    """Fit ``modes`` second-order modes, gain and delay from input ``u`` to output ``y``.

    ``band_hz`` bounds the natural frequencies (default 0.2 Hz to 0.4 fs); ``n_taps`` the FIR
    equivalent length (default from the stage-1 decay, at most ``MAX_TAPS``).
    """
    u = np.asarray(u, float).ravel()
    y = np.asarray(y, float).ravel()
    if u.size != y.size:
        raise InputError(f"input and output lengths differ ({u.size} vs {y.size})")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise InputError("input or output contains NaN or infinity")
    if not 1 <= modes <= 8:
        raise InputError(f"--modes must be between 1 and 8, got {modes}")
    if not 0.05 <= holdout_fraction <= 0.5:
        raise InputError(f"hold-out fraction must be in [0.05, 0.5], got {holdout_fraction}")
    band = (0.2, 0.4 * fs_hz) if band_hz is None else (float(band_hz[0]), float(band_hz[1]))
    if not 0 < band[0] < band[1] < fs_hz / 2:
        raise InputError(f"band {band[0]:g}-{band[1]:g} Hz must lie inside 0-{fs_hz / 2:g} Hz")
    split = round(u.size * (1 - holdout_fraction))
    if split < 256 or u.size - split < 64:
        raise InputError(f"record of {u.size} samples is too short for a modal fit")
    if n_taps is not None and not 2 <= n_taps <= split // 2:
        raise InputError(f"--taps {n_taps} must be between 2 and half the estimation record")
    ue, ye = u[:split], y[:split]
    est = frf_estimates(ue, ye, fs_hz, segment_s)
    coh = np.clip(est.coherence, 0.0, 0.999)
    sel = (est.frequency_hz > 0) & (est.frequency_hz <= min(1.25 * band[1], 0.45 * fs_hz))
    sel &= (coh >= 0.3) & (np.abs(est.h1) > 0)
    if np.count_nonzero(sel) < 3 * modes + 2:
        raise InputError("too few frequency bins with coherence >= 0.3 for a modal fit")
    f, h = est.frequency_hz[sel], est.h1[sel]
    weight = coh[sel] / (1 - coh[sel]) / np.abs(h) ** 2
    weight /= weight.sum()
    stage1 = _frf_stage(f, h, weight, modes, band, fs_hz, max_delay_s)
    oe_taps = min(taps_needed(stage1[0], stage1[1], stage1[3], fs_hz, 1e-3), OE_MAX_TAPS,
                  split // 2)
    fk, zk, gk, tau, oe, f_std, z_std, g_std = _time_stage(ue, ye, fs_hz, stage1, band,
                                                           max_delay_s, oe_taps)
    taps = n_taps or min(taps_needed(fk, zk, tau, fs_hz), split // 2)
    h_fir = modal_taps(fk, zk, gk, tau, fs_hz, taps)
    y_hat = signal.lfilter(h_fir, 1.0, u)
    return ModalResult(fk, zk, gk, float(tau), h_fir, float(fs_hz),
                       fit_percent(y[split:], y_hat[split:]), stage1[4], oe, f_std, z_std,
                       g_std)
