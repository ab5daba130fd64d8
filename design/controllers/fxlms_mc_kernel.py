"""Kernel of the multichannel narrow-band FXLMS (``fxlms-mc``): all errors update each actuator.

Per target tone m, each actuator j has a sin/cos weight pair (w_s, w_c) on the references
x_0 = sin(2 pi phi_m), x_1 = cos(2 pi phi_m) (phase accumulator and rotation as in
:mod:`design.controllers.fxlms`); u_j = sum_m w_mjs x_0 + w_mjc x_1. The filtered references of
path (i, j) come from F_ij(f_m) = a + j b (the step rule's filtered response, below):
x'_ij0 = a x_0 + b x_1, x'_ij1 = a x_1 - b x_0, and every actuator's weights are updated from
ALL the errors (error convention e = d + S u):

    w_mjs <- (1 - gamma_m) w_mjs - mu_m sum_i e_i x'_ij0,   w_mjc likewise with x'_ij1,

i.e. in complex form V <- V - (mu / 2) F^H E (:mod:`design.controllers.mimo_rules`). F = S_hat
for the "normalised" and "absolute" rules and F = S_hat (S_hat^H S_hat + delta I)^-1 for
"newton" (a complex Gauss-Jordan solve, no pivoting: the matrix is Hermitian positive definite).
F and the step are recomputed only when a tone's frequency or S_hat changes (on-line version).
Watchdog: a non-finite error or one beyond the error limit on ANY channel trips (no adaptation
that sample), as do oversized weights; anti-windup and clipping act per actuator (while |u_j|
exceeds the limit, actuator j's weights at every tone leak by 0.01 (|u_j| - U) / |u_j|).

``params`` (after the header) [8] n_err, [9] n_cmd, [10] M, [11] L, [12] mode (0 fixed,
1 harmonics), [13] rule (0 absolute, 1 normalised, 2 newton), [14] regularization,
[15] floor, [16] initial fundamental (NaN if none), [17] reserved; [18 + 3m] f_m or h_m,
[19 + 3m] mu_m (absolute) or alpha_m, [20 + 3m] 1 - gamma_m; then at T0 = 18 + 3M the off-line
S_hat taps S0, path (i, j) at T0 + (i n_cmd + j) L.
``state`` [2] fundamental in use, [3] S_hat version; [4 : 4 + 2 M n_cmd] weights, pair (m, j) at
4 + 2 (m n_cmd + j); then per tone at B_m = 4 + 2 M n_cmd + m (8 + 2 P) (P = n_err n_cmd):
[B] phase, [B+1 : B+3] sin, cos of the next sample's phase, [B+3 : B+5] cos w, sin w,
[B+5] f / fs, [B+6] frequency F was computed for (NaN: not yet), [B+7] step,
[B+8 : B+8+2P] F (a, b) of path (i, j) at 2 (i n_cmd + j); then the scratch of the refresh:
S_hat(f) (2P), S0(f) (2P), the Gram matrix (2 n_cmd^2) and the solve's right side (2P).
"""

from __future__ import annotations

import math

from design.controllers.common import (
    P_FS,
    P_NCMD,
    P_NERR,
    P_UMAX,
    S_COUNT,
    TWO_PI,
    clip,
    error_ok,
    trip,
    weights_bad,
)
from design.controllers.fxlms import ANTI_WINDUP_GAIN, RESYNC_SAMPLES
from seatbase.kernel_cache import cached_kernel

CODE = 11  # kernel code of fxlms-mc (params[0])

MC_M, MC_L, MC_MODE, MC_RULE, MC_REG, MC_FLOOR, MC_F0 = 10, 11, 12, 13, 14, 15, 16
MC_CH = 18
ST_F0, ST_VERSION, ST_W = 2, 3, 4
RULE_CODES = {"absolute": 0, "normalised": 1, "newton": 2}


def tone_block(n_err: int, n_cmd: int) -> int:
    """Length of one tone's block in the state."""
    return 8 + 2 * n_err * n_cmd


def state_length(m_count: int, n_err: int, n_cmd: int) -> int:
    """Length of the ``fxlms-mc`` state (weights, tone blocks, refresh scratch)."""
    p = n_err * n_cmd
    return ST_W + 2 * m_count * n_cmd + m_count * tone_block(n_err, n_cmd) + 6 * p + 2 * n_cmd**2


def taps_offset(m_count: int) -> int:
    """Index of the first off-line S_hat tap in ``params``."""
    return MC_CH + 3 * m_count


@cached_kernel()
def _solve_newton(state, sc, n_err, n_cmd, delta):
    """F^H = (S^H S + delta I)^-1 S^H by Gauss-Jordan on the scratch at ``sc``; F -> S slots."""
    p = n_err * n_cmd
    g0 = sc + 4 * p
    x0 = g0 + 2 * n_cmd * n_cmd
    for r in range(n_cmd):  # Gram matrix G[r, q] = sum_i conj(S_ir) S_iq, right side S^H
        for q in range(n_cmd):
            gr = 0.0
            gi = 0.0
            for i in range(n_err):
                ar = state[sc + 2 * (i * n_cmd + r)]
                ai = state[sc + 2 * (i * n_cmd + r) + 1]
                br = state[sc + 2 * (i * n_cmd + q)]
                bi = state[sc + 2 * (i * n_cmd + q) + 1]
                gr += ar * br + ai * bi
                gi += ar * bi - ai * br
            if r == q:
                gr += delta
            state[g0 + 2 * (r * n_cmd + q)] = gr
            state[g0 + 2 * (r * n_cmd + q) + 1] = gi
        for i in range(n_err):
            state[x0 + 2 * (r * n_err + i)] = state[sc + 2 * (i * n_cmd + r)]
            state[x0 + 2 * (r * n_err + i) + 1] = -state[sc + 2 * (i * n_cmd + r) + 1]
    for c in range(n_cmd):
        pr = state[g0 + 2 * (c * n_cmd + c)]
        pi = state[g0 + 2 * (c * n_cmd + c) + 1]
        den = pr * pr + pi * pi
        qr = pr / den  # 1 / pivot
        qi = -pi / den
        for q in range(n_cmd):
            _cmul_into(state, g0 + 2 * (c * n_cmd + q), qr, qi)
        for i in range(n_err):
            _cmul_into(state, x0 + 2 * (c * n_err + i), qr, qi)
        for r in range(n_cmd):
            if r == c:
                continue
            fr = state[g0 + 2 * (r * n_cmd + c)]
            fi = state[g0 + 2 * (r * n_cmd + c) + 1]
            for q in range(n_cmd):
                _caxpy(state, g0 + 2 * (r * n_cmd + q), g0 + 2 * (c * n_cmd + q), fr, fi)
            for i in range(n_err):
                _caxpy(state, x0 + 2 * (r * n_err + i), x0 + 2 * (c * n_err + i), fr, fi)
    for i in range(n_err):  # F_ij = conj(X_ji)
        for j in range(n_cmd):
            state[sc + 2 * (i * n_cmd + j)] = state[x0 + 2 * (j * n_err + i)]
            state[sc + 2 * (i * n_cmd + j) + 1] = -state[x0 + 2 * (j * n_err + i) + 1]


@cached_kernel(inline="always")
def _cmul_into(state, k, qr, qi):
    """state[k] + j state[k+1] *= qr + j qi."""
    xr = state[k]
    xi = state[k + 1]
    state[k] = xr * qr - xi * qi
    state[k + 1] = xr * qi + xi * qr


@cached_kernel(inline="always")
def _caxpy(state, k, src, fr, fi):
    """state[k] + j state[k+1] -= (fr + j fi) (state[src] + j state[src+1])."""
    sr = state[src]
    si = state[src + 1]
    state[k] -= fr * sr - fi * si
    state[k + 1] -= fr * si + fi * sr


@cached_kernel()
def _refresh(state, params, taps, t0, m, f, tb, sc):
    """F and the step of tone m at frequency f from S_hat = taps[t0:] (and S0), rotation."""
    fs = params[P_FS]
    n_err = int(params[P_NERR])
    n_cmd = int(params[P_NCMD])
    n_taps = int(params[MC_L])
    p = n_err * n_cmd
    s0 = MC_CH + 3 * int(params[MC_M])
    w = TWO_PI * f / fs
    cw = math.cos(w)
    sw = math.sin(w)
    for q in range(4 * p):
        state[sc + q] = 0.0
    ck = 1.0
    sk = 0.0
    for k in range(n_taps):
        for q in range(p):
            h = taps[t0 + q * n_taps + k]
            h0 = params[s0 + q * n_taps + k]
            state[sc + 2 * q] += h * ck
            state[sc + 2 * q + 1] -= h * sk
            state[sc + 2 * p + 2 * q] += h0 * ck
            state[sc + 2 * p + 2 * q + 1] -= h0 * sk
        nc = ck * cw - sk * sw
        sk = sk * cw + ck * sw
        ck = nc
    trace = 0.0
    trace0 = 0.0
    for q in range(p):
        trace += state[sc + 2 * q] ** 2 + state[sc + 2 * q + 1] ** 2
        trace0 += state[sc + 2 * p + 2 * q] ** 2 + state[sc + 2 * p + 2 * q + 1] ** 2
    big = trace if trace > trace0 else trace0
    rule = params[MC_RULE]
    mu = params[MC_CH + 3 * m + 1]
    if rule == 1.0:
        mu = mu / (big + params[MC_FLOOR])
    elif rule == 2.0:
        _solve_newton(state, sc, n_err, n_cmd, params[MC_REG] * big + params[MC_FLOOR])
    for q in range(2 * p):
        state[tb + 8 + q] = state[sc + q]
    state[tb + 3] = cw
    state[tb + 4] = sw
    state[tb + 5] = f / fs
    state[tb + 6] = f
    state[tb + 7] = mu


@cached_kernel()
def mc_narrowband_step(state, params, taps, t0, version, errors, frequency_hz, update, y_out):
    """One multichannel narrow-band sample: y_out[j] = actuator j's output (not limited)."""
    fs = params[P_FS]
    n_err = int(params[P_NERR])
    n_cmd = int(params[P_NCMD])
    m_count = int(params[MC_M])
    harmonics = params[MC_MODE] != 0.0
    if harmonics and frequency_hz > 0.0 and frequency_hz < math.inf:
        state[ST_F0] = frequency_hz
    f0 = state[ST_F0]
    nyquist = 0.5 * fs
    block = 8 + 2 * n_err * n_cmd
    b0 = ST_W + 2 * m_count * n_cmd
    sc = b0 + m_count * block
    stale = version != state[ST_VERSION]
    resync = state[S_COUNT] % RESYNC_SAMPLES == 0.0
    for j in range(n_cmd):
        y_out[j] = 0.0
    for m in range(m_count):
        pb = MC_CH + 3 * m
        f = params[pb] * f0 if harmonics else params[pb]
        if not (f > 0.0 and f < nyquist):
            continue
        tb = b0 + m * block
        fresh = stale or f != state[tb + 6]
        if fresh:
            _refresh(state, params, taps, t0, m, f, tb, sc)
        phase = state[tb]
        if fresh or resync:
            s = math.sin(TWO_PI * phase)
            c = math.cos(TWO_PI * phase)
        else:
            s = state[tb + 1]
            c = state[tb + 2]
        mu = state[tb + 7]
        keep = params[pb + 2]
        for j in range(n_cmd):
            wi = ST_W + 2 * (m * n_cmd + j)
            w_s = state[wi]
            w_c = state[wi + 1]
            if update:
                gs = 0.0
                gc = 0.0
                for i in range(n_err):
                    fb = tb + 8 + 2 * (i * n_cmd + j)
                    a = state[fb]
                    b = state[fb + 1]
                    gs += errors[i] * (a * s + b * c)
                    gc += errors[i] * (a * c - b * s)
                w_s = keep * w_s - mu * gs
                w_c = keep * w_c - mu * gc
                state[wi] = w_s
                state[wi + 1] = w_c
            y_out[j] += w_s * s + w_c * c
        cd = state[tb + 3]
        sd = state[tb + 4]
        state[tb + 1] = s * cd + c * sd
        state[tb + 2] = c * cd - s * sd
        phase += state[tb + 5]
        if phase >= 1.0:
            phase -= 1.0
        state[tb] = phase
    state[ST_VERSION] = version


@cached_kernel()
def errors_ok(params, errors):
    """True when every error is finite and within the error limit."""
    for i in range(errors.size):
        if not error_ok(params, errors[i]):
            return False
    return True


@cached_kernel()
def limit_outputs(state, params, y_out):
    """Per actuator: anti-windup of its weights (every tone) on y_out[j], then the clip."""
    n_cmd = int(params[P_NCMD])
    m_count = int(params[MC_M])
    limit = params[P_UMAX]
    for j in range(n_cmd):
        size = abs(y_out[j])
        if size > limit and size < math.inf:
            shrink = 1.0 - ANTI_WINDUP_GAIN * (size - limit) / size
            for m in range(m_count):
                wi = ST_W + 2 * (m * n_cmd + j)
                state[wi] *= shrink
                state[wi + 1] *= shrink
        y_out[j] = clip(params, y_out[j])


@cached_kernel()
def fxlms_mc_kernel(state, params, errors, reference, frequency_hz, commands_out):
    """Multichannel narrow-band FXLMS (multichannel contract): commands_out <- the commands."""
    lo = ST_W
    hi = ST_W + 2 * int(params[MC_M]) * int(params[P_NCMD])
    state[S_COUNT] += 1.0
    ok = errors_ok(params, errors)
    if not ok:
        trip(state, params, lo, hi)
    mc_narrowband_step(state, params, params, MC_CH + 3 * int(params[MC_M]), 0.0, errors,
                       frequency_hz, ok, commands_out)
    if weights_bad(state, params, lo, hi):
        trip(state, params, lo, hi)
        for j in range(commands_out.size):
            commands_out[j] = 0.0
        return
    limit_outputs(state, params, commands_out)
