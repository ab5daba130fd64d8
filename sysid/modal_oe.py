"""Time-domain output-error refinement of a common-pole modal model, without truncation.

The model is the one of ``sysid.modal_frf.ModalModel`` sampled by impulse invariance, as its
``taps`` are: with p_k = exp(lambda_k T) (continuous pole lambda_k) and the state
x_k[t] = p_k x_k[t - 1] + u[t],

    y_o[t] = sum_k 2 Re(c_ok x_k[t] + a_ok p_k^t) + d_o u[t] + e_o[t],

c_ok = T r_ok (r_ok the residue at output o) and d_o = high_o - sum_k Re(c_ok) (the halved
first tap). a_ok p_k^t is the free response to the unknown initial state (the record need not
start at rest). A zero-order-held input changes only d_o (b z^-1 / (1 - p z^-1) =
(b / p) (1 / (1 - p z^-1) - 1)), so a sampled structure is represented exactly. The recursion
is an IIR filter, so a lightly damped mode is simulated over the whole record (an FIR
equivalent would have to be truncated, which biases its damping up).

Given the poles the model is linear in (c, a, d): the poles are found by variable projection
(Gauss-Newton with Levenberg-Marquardt damping on the projected residual, the linear
parameters re-solved at each step), each output weighted by the inverse standard deviation of
its residual at the starting poles. The covariance of all parameters is s^2 (J^T J)^-1 of the
residual's Jacobian J at the optimum, each output then weighted by its final residual level
(s^2, the weighted cost per degree of freedom, is then about 1), and the standard
uncertainties of frequency, damping and each mode's static gain -2 Re(r / lambda) follow to
first order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from seatbase.errors import InputError

MAX_ITERATIONS = 30
DAMPING_LIMITS = (1e-5, 0.9)


@dataclass(frozen=True)
class OutputErrorFit:
    """Result of ``refine_output_error``: poles (``frequency_hz``, ``damping``), continuous
    ``residues`` (n_out, n_modes), feedthrough ``high`` (n_out,), standard uncertainties
    ``frequency_std_hz``, ``damping_std`` and ``gain_std`` (n_out, n_modes) of the static gains,
    ``significance`` (n_out, n_modes): |r| over its standard uncertainty, the r.m.s. residual
    per output ``residual_rms`` (output unit), the weighted cost per degree of freedom
    ``cost_per_dof``, and ``iterations``."""

    frequency_hz: np.ndarray
    damping: np.ndarray
    residues: np.ndarray
    high: np.ndarray
    frequency_std_hz: np.ndarray
    damping_std: np.ndarray
    gain_std: np.ndarray
    significance: np.ndarray
    residual_rms: np.ndarray
    cost_per_dof: float
    iterations: int


def _poles(frequency_hz, damping, ts):
    w = 2 * np.pi * frequency_hz
    root = np.sqrt(1 - damping**2)
    lam = -damping * w + 1j * w * root
    dlam = np.stack([2 * np.pi * (-damping + 1j * root), w * (-1 - 1j * damping / root)])
    return lam, np.exp(lam * ts), dlam


def _regressors(u, p, n):
    """States x_k (K, n) driven by u, their derivative in p, the free responses p^t and
    theirs."""
    t = np.arange(n)
    x = np.array([signal.lfilter([1.0], [1.0, -pk], u[:n].astype(complex)) for pk in p])
    dx = np.array([signal.lfilter([0.0, 1.0], [1.0, -2 * pk, pk * pk],
                                  u[:n].astype(complex)) for pk in p])
    free = np.exp(np.log(p)[:, None] * t[None, :])
    dfree = t[None, :] * free / p[:, None]
    return x, dx, free, dfree


def _linear_basis(x, free, u):
    """Real columns of the linear problem of one output: Re/Im of c and a, and d."""
    return np.column_stack([2 * x.real.T, -2 * x.imag.T, 2 * free.real.T, -2 * free.imag.T,
                            u])


def _solve(frequency_hz, damping, u, y, ts, weights, with_jacobian):
    """Linear parameters for fixed poles, the weighted residual and (optionally) the
    Jacobian of the residual in the poles, columns [f, z] with the linear parameters held,
    and the QR factors (q, r) of the linear parameters' columns."""
    n = y.shape[1]
    k = frequency_hz.size
    _, p, dlam = _poles(frequency_hz, damping, ts)
    x, dx, free, dfree = _regressors(u, p, n)
    basis = _linear_basis(x, free, u[:n])
    q, r = np.linalg.qr(basis)
    coefs, residual = [], []
    for o in range(y.shape[0]):
        coefs.append(np.linalg.lstsq(r, q.T @ y[o], rcond=None)[0])
        residual.append(weights[o] * (y[o] - basis @ coefs[-1]))
    residual = np.concatenate(residual)
    if not with_jacobian:
        return coefs, residual, None, (q, r)
    jac = np.zeros((y.shape[0] * n, 2 * k))
    dpdtheta = ts * p[None, :] * dlam  # (2, K): dp / d(f, z)
    for o, theta in enumerate(coefs):
        c = theta[:k] + 1j * theta[k : 2 * k]
        a = theta[2 * k : 3 * k] + 1j * theta[3 * k : 4 * k]
        dy_dp = c[:, None] * dx + a[:, None] * dfree  # (K, n)
        block = np.hstack([-weights[o] * 2 * np.real(dy_dp * dpdtheta[j][:, None]).T
                           for j in range(2)])
        jac[o * n : (o + 1) * n] = block
    return coefs, residual, jac, (q, r)


def refine_output_error(u, y, fs_hz: float, frequency_hz, damping, band_hz=None
                        ) -> OutputErrorFit:
    """Output-error fit of the modes from the starting poles (module docstring).

    Parameters
    ----------
    u : (n,) array
        Input of the estimation data.
    y : (n_out, n) array
        Outputs of the estimation data.
    fs_hz : float
        Sampling rate, Hz.
    frequency_hz, damping : (K,) arrays
        Starting poles (Hz, relative damping).
    band_hz : (float, float), optional
        Bounds of the natural frequencies, Hz (default 0 to Nyquist).
    """
    u = np.asarray(u, float)
    y = np.atleast_2d(np.asarray(y, float))
    f = np.asarray(frequency_hz, float).copy()
    z = np.clip(np.asarray(damping, float), *DAMPING_LIMITS)
    k = f.size
    if k == 0 or y.shape[1] != u.size or u.size < 10 * (4 * k + 1):
        raise InputError(f"output error: {u.size} samples are too few for {k} modes")
    ts = 1 / fs_hz
    low, high = (1e-6, 0.5 * fs_hz) if band_hz is None else band_hz
    weights = np.ones(y.shape[0])
    _, res, _, _ = _solve(f, z, u, y, ts, weights, False)
    n = y.shape[1]
    weights = 1 / np.maximum(np.sqrt(np.mean(res.reshape(y.shape[0], n) ** 2, axis=1)),
                             np.finfo(float).tiny)
    coefs, res, jac, qr = _solve(f, z, u, y, ts, weights, True)
    cost = float(res @ res)
    mu = 1e-3
    iterations = 0
    while iterations < MAX_ITERATIONS:
        iterations += 1
        jr = _projected(jac, qr[0], y.shape[0])
        scale = np.maximum(np.sqrt(np.sum(jr**2, axis=0)), np.finfo(float).tiny)
        js = jr / scale
        g = js.T @ res
        h = js.T @ js
        improved = False
        while mu < 1e8:
            step = -np.linalg.solve(h + mu * np.diag(np.diag(h) + 1e-12), g) / scale
            f_new = np.clip(f + step[:k], low, high)
            z_new = np.clip(z + step[k:], *DAMPING_LIMITS)
            _, res_new, _, _ = _solve(f_new, z_new, u, y, ts, weights, False)
            cost_new = float(res_new @ res_new)
            if cost_new < cost:
                improved = True
                break
            mu *= 10
        if not improved:
            break
        done = (cost - cost_new) <= 1e-10 * cost
        f, z, mu = f_new, z_new, max(mu / 10, 1e-9)
        coefs, res, jac, qr = _solve(f, z, u, y, ts, weights, True)
        cost = float(res @ res)
        if done:
            break
    # the covariance with each output weighted by its own final residual level
    raw = res.reshape(y.shape[0], n) / weights[:, None]
    weights = 1 / np.maximum(np.sqrt(np.mean(raw**2, axis=1)), np.finfo(float).tiny)
    coefs, res, jac, qr = _solve(f, z, u, y, ts, weights, True)
    return _result(f, z, coefs, res, jac, qr, weights, ts, iterations)


def likelihood_ratio(smaller: OutputErrorFit, larger: OutputErrorFit, samples: int) -> float:
    """Gaussian log-likelihood ratio statistic of ``larger`` against ``smaller`` (nested fits
    of ``samples`` samples per output): sum_o N (s_o^2 - l_o^2) / l_o^2 with the residual
    mean squares s_o^2 and l_o^2; about chi^2 with the number of added parameters as degrees
    of freedom when the added modes are not there."""
    small, large = smaller.residual_rms**2, larger.residual_rms**2
    return float(samples * np.sum((small - large) / np.maximum(large, np.finfo(float).tiny)))


def _projected(jac, q, n_out):
    """The poles' Jacobian with the part the linear parameters follow removed, per output."""
    n = q.shape[0]
    out = np.empty_like(jac)
    for o in range(n_out):
        block = jac[o * n : (o + 1) * n]
        out[o * n : (o + 1) * n] = block - q @ (q.T @ block)
    return out


def _result(f, z, coefs, res, jac, qr, weights, ts, iterations):
    """Covariance of all parameters from the full Jacobian [poles, linear per output]."""
    k = f.size
    n_out = len(coefs)
    q, r = qr
    n = q.shape[0]
    n_lin = q.shape[1]
    n_par = 2 * k + n_out * n_lin
    dof = max(res.size - n_par, 1)
    s2 = float(res @ res) / dof
    # J^T J from blocks: the linear columns of output o are -w_o B with B = q r
    info = np.zeros((n_par, n_par))
    info[: 2 * k, : 2 * k] = jac.T @ jac
    for o in range(n_out):
        block = jac[o * n : (o + 1) * n]
        sl = slice(2 * k + o * n_lin, 2 * k + (o + 1) * n_lin)
        info[sl, sl] = weights[o] ** 2 * np.eye(n_lin)
        info[: 2 * k, sl] = -weights[o] * (block.T @ q)
        info[sl, : 2 * k] = info[: 2 * k, sl].T
    # in the orthonormal coordinates v = r theta of the linear parameters
    cov_v = s2 * np.linalg.pinv(info)
    lam, _, dlam = _poles(f, z, ts)
    residues, high, gain_std, significance = [], [], [], []
    rinv = np.linalg.pinv(r)
    for o, theta in enumerate(coefs):
        c = theta[:k] + 1j * theta[k : 2 * k]
        residues.append(c / ts)
        high.append(theta[4 * k] + np.sum(c.real))
        sl = slice(2 * k + o * n_lin, 2 * k + (o + 1) * n_lin)
        var_theta = np.diag(rinv @ cov_v[sl, sl] @ rinv.T)
        spread = np.sqrt(np.maximum(var_theta[:k] + var_theta[k : 2 * k], 0.0))
        significance.append(np.abs(c) / np.maximum(spread, np.finfo(float).tiny))
        stds = []
        for m in range(k):
            # gain -2 Re(c / (T lambda)): gradient in (f_m, z_m) and theta (Re c_m, Im c_m)
            dgdl = 2 * c[m] / (ts * lam[m] ** 2)
            g_theta = np.zeros(n_lin)
            g_theta[m] = -2 * np.real(1 / (ts * lam[m]))
            g_theta[k + m] = 2 * np.imag(1 / (ts * lam[m]))
            grad = np.zeros(n_par)
            grad[m] = np.real(dgdl * dlam[0, m])
            grad[k + m] = np.real(dgdl * dlam[1, m])
            grad[sl] = rinv.T @ g_theta  # theta = r^-1 v
            stds.append(float(np.sqrt(max(grad @ cov_v @ grad, 0.0))))
        gain_std.append(stds)
    std = np.sqrt(np.maximum(np.diag(cov_v[: 2 * k, : 2 * k]), 0.0))
    rms = np.sqrt(np.mean((res.reshape(n_out, n) / weights[:, None]) ** 2, axis=1))
    return OutputErrorFit(f, z, np.array(residues), np.array(high), std[:k], std[k : 2 * k],
                          np.array(gain_std), np.array(significance), rms, s2, iterations)


def simulate(u, fs_hz: float, frequency_hz, damping, residues, high) -> np.ndarray:
    """Outputs (n_out, n) of the modal model (module docstring) for ``u`` from rest."""
    u = np.asarray(u, float)
    _, p, _ = _poles(np.asarray(frequency_hz, float), np.asarray(damping, float), 1 / fs_hz)
    x = np.array([signal.lfilter([1.0], [1.0, -pk], u.astype(complex)) for pk in p])
    c = np.atleast_2d(residues) / fs_hz
    d = np.asarray(high, float) - np.sum(c.real, axis=1)
    return 2 * np.real(c @ x) + d[:, None] * u[None, :]
