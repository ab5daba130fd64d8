"""On-line path identification kernels (thesis sections 7.4-7.5): time-domain LMS and FBLMS.

Both algorithms are numba ``@njit(cache=True)`` kernels that keep ALL their state in one flat
float64 array (mutated in place) and their constants in another, so that a controller kernel can
embed them and a C99 port can mirror the layout. One sample goes in per call:
``x`` is the identification input (the auxiliary white noise v(n) of eq. 7.27-7.30, or the
actuator command), ``d`` the measured output (the error sensor e(n)); the return value is the
modelling error ``e'(n) = d(n) - s_hat(n) * x(n)`` (eq. 7.27), computed with the weights that
are current at that sample. The whole-record drivers ``lms_identify`` / ``fblms_identify`` loop
over exactly the same kernels (``fblms_run`` a whole block at a time, with the block kernels of
``fblms_push_deferred``: the same numbers as ``fblms_push`` sample by sample).

LMS (eq. 7.30, with optional leakage)
    ``params`` (``LMS_NPARAMS`` = 3): [0] L taps, [1] mu (step), [2] gamma (leakage; the weights
    are scaled by 1 - mu gamma before each update, 0 = plain LMS).
    ``state`` (``4 + 3 L``): [0] p, the write index of the input ring (0..L-1); [1] samples
    seen; [2] diverged flag (1 once |e'| exceeded ``DIVERGED_LEVEL`` or became NaN: from then on
    the weights are frozen); [3] last e'; [4 : 4+L] weights w[0..L-1] (w[0] multiplies x(n));
    [4+L : 4+3L] input ring stored twice (x written at p and p+L) so that
    ring[p : p+L] = [x(n), x(n-1), ..., x(n-L+1)] is contiguous.
    Stability (eq. 7.21): 0 < mu < 2 / (L P_x); ``lms_identify`` takes the normalised step
    mu_bar = mu L P_x.

FBLMS (eq. 7.31-7.35, constrained, overlap-save with 50 % overlap, block length = L)
    ``params`` (``FBLMS_NPARAMS`` = 5): [0] L taps, [1] mu0 (dimensionless), [2] beta (power
    smoothing, eq. 7.35), [3] c (weight of the error power in the normalisation), [4] eps (small
    absolute power floor).
    ``state`` (``4 + 4 L + 2 (L+1)``): [0] pos, samples collected in the current block
    (0..L-1); [1] blocks completed; [2] diverged flag; [3] last e'; [4 : 4+L] time-domain
    weights; [4+L : 4+3L] the last 2L inputs in time order (previous block, then the current
    one); [4+3L : 4+4L] the modelling errors of the current block; [4+4L : 5+5L] P_x,i, the
    smoothed input power per bin i = 0..L; [5+5L : 6+6L] P_e,i, the smoothed error power.
    At the end of each block (N = 2L point real FFTs, bins i = 0..L):
    X = FFT[x(kL-L) .. x(kL+L-1)] (eq. 7.33), E = FFT[0 .. 0, e'(kL) .. e'(kL+L-1)],
    P_x,i <- beta P_x,i + (1-beta) |X_i|^2, P_e,i <- beta P_e,i + (1-beta) |E_i|^2
    (both set to the block's own value on the first block),
    mu_i = mu0 / (P_x,i + c P_e,i + eps), and the constrained gradient
    w <- w + first L samples of IFFT[mu_i conj(X_i) E_i] (eq. 7.32: the last L gradient samples
    are discarded, i.e. FFT[[w; 0]] is the frequency-domain weight vector of eq. 7.31).
    The thesis's eq. 7.34 normalises by the error power alone (mu0 / P_e,i); taken literally
    that step grows without bound as the error falls to the noise floor and diverges. Here the
    input power keeps the standard FBLMS normalisation and c P_e,i keeps the thesis's intent:
    a smaller step in the bins that carry uncancelled vibration. With white input of variance
    s2, |X_i|^2 ~ 2 L s2, so with c = 0 the update equals block LMS with mu = mu0 / (2 L s2),
    i.e. a normalised LMS step mu_bar = mu0 / 2.
    The model output inside a block is computed sample by sample with that block's (fixed)
    weights, which is exactly the overlap-save output of the block but available without the
    block delay; only the adaptation uses the FFTs. ``fblms_push_deferred`` (same layout, same
    numbers) skips the per-sample output: it keeps d(n) in the error slots and forms the whole
    block's errors at the block end (for callers that need only the weights).
    Cost per block: the L model outputs as L^2 multiply-adds (``accumulate_outputs``: the loop
    over the L outputs innermost, so that they vectorise with each output still summed in the
    order of ``fblms_push``), and three 2L-point real FFTs (rocket-fft's numba ``np.fft.rfft`` /
    ``irfft``, whose plans are cached, into buffers that ``fblms_run`` allocates once).

The multi-input multi-output FBLMS (the same algorithm for an n_out x n_in path, sharing each
output's model error) is in :mod:`sysid.adaptive_multi`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid.timeseries import check_record

LMS_NPARAMS = 3
FBLMS_NPARAMS = 5
DIVERGED_LEVEL = 1e100
_HEADER = 4


# ----------------------------------------------------------------------------- LMS
def lms_new_params(taps: int, mu: float, leakage: float = 0.0) -> np.ndarray:
    """Return the LMS constants [L, mu, gamma] (layout in the module docstring)."""
    return np.array([float(taps), float(mu), float(leakage)])


def lms_new_state(taps: int) -> np.ndarray:
    """Return a zeroed LMS state of length 4 + 3 ``taps`` (zero weights, empty input ring)."""
    return np.zeros(_HEADER + 3 * int(taps))


@cached_kernel(fastmath={"reassoc", "contract"})
def lms_push(state, params, x, d):
    """Push one sample into the time-domain LMS identifier; return e' = d - s_hat * x.

    The weights and the (reversed, doubled) input ring are taken as views so that LLVM
    vectorises both loops; ``reassoc`` lets it reorder the dot product's sum (this kernel has
    no C twin to match bit for bit).
    """
    n_taps = int(params[0])
    mu = params[1]
    shrink = 1.0 - mu * params[2]
    weights = state[_HEADER : _HEADER + n_taps]
    ring = state[_HEADER + n_taps : _HEADER + 3 * n_taps]
    p = int(state[0]) - 1
    if p < 0:
        p = n_taps - 1
    state[0] = p
    ring[p] = x
    ring[p + n_taps] = x
    recent = ring[p : p + n_taps]
    y = 0.0
    for j in range(n_taps):
        y += weights[j] * recent[j]
    e = d - y
    state[1] += 1.0
    state[3] = e
    if state[2] != 0.0:
        return e
    if not abs(e) < DIVERGED_LEVEL:
        state[2] = 1.0
        return e
    g = mu * e
    if shrink != 1.0:
        for j in range(n_taps):
            weights[j] = shrink * weights[j] + g * recent[j]
    else:
        for j in range(n_taps):
            weights[j] += g * recent[j]
    return e


@cached_kernel()
def model_taps(state, params):
    """Return a copy of the weights (the FIR estimate s_hat, taps[0] multiplies x(n)) of an
    LMS or an FBLMS state: both keep them right after the header."""
    n_taps = int(params[0])
    return state[_HEADER : _HEADER + n_taps].copy()


lms_taps = model_taps


@cached_kernel()
def lms_run(state, params, x, d):
    """Push whole arrays through ``lms_push``; return the modelling errors e'."""
    out = np.empty(x.size)
    for n in range(x.size):
        out[n] = lms_push(state, params, x[n], d[n])
    return out


# --------------------------------------------------------------------------- FBLMS
def fblms_new_params(
    taps: int, mu0: float, beta: float = 0.9, c: float = 0.0, eps: float = 1e-12
) -> np.ndarray:
    """Return the FBLMS constants [L, mu0, beta, c, eps] (layout in the module docstring)."""
    return np.array([float(taps), float(mu0), float(beta), float(c), float(eps)])


def fblms_new_state(taps: int) -> np.ndarray:
    """Return a zeroed FBLMS state of length 4 + 4 ``taps`` + 2 (``taps`` + 1)."""
    n_taps = int(taps)
    return np.zeros(_HEADER + 4 * n_taps + 2 * (n_taps + 1))


@cached_kernel()
def fblms_work(n_taps):
    """Return the scratch buffers of one FBLMS block update, allocated once by a caller that
    runs many blocks (the whole-record driver) and reused: the 2L-point spectra of the inputs
    and of the errors/gradient (complex, L + 1 bins each) and a real 2L buffer (the padded
    errors, then the gradient; its second half first accumulates the block's model outputs)."""
    return (np.empty(n_taps + 1, dtype=np.complex128), np.empty(n_taps + 1, dtype=np.complex128),
            np.empty(2 * n_taps))


@cached_kernel(inline="always")
def _step_times_conj_x_times_e(mu, xr, xi, er, ei):
    """mu conj(X) E for X = xr + j xi, E = er + j ei, in real arithmetic: the same numbers as
    the complex product (mu (xr - j xi)) E (only the sign of an exact zero may differ)."""
    a = mu * xr
    b = mu * xi
    return complex(a * er + b * ei, a * ei - b * er)


@cached_kernel()
def _fblms_update(state, params, spec_x, spec_e, buf):
    """The block's weight update (FFTs into the preallocated ``fblms_work`` buffers)."""
    n_taps = int(params[0])
    mu0 = params[1]
    beta = params[2]
    c = params[3]
    eps = params[4]
    w0 = _HEADER
    x0 = w0 + n_taps
    e0 = x0 + 2 * n_taps
    px0 = e0 + n_taps
    pe0 = px0 + n_taps + 1
    np.fft.rfft(state[x0 : x0 + 2 * n_taps], out=spec_x)
    buf[:n_taps] = 0.0
    buf[n_taps:] = state[e0 : e0 + n_taps]
    np.fft.rfft(buf, out=spec_e)
    first = state[1] == 0.0
    p_x = state[px0 : px0 + n_taps + 1]
    p_e = state[pe0 : pe0 + n_taps + 1]
    new = 1.0 - beta
    for i in range(n_taps + 1):
        xr = spec_x[i].real
        xi = spec_x[i].imag
        er = spec_e[i].real
        ei = spec_e[i].imag
        px = xr * xr + xi * xi
        pe = er * er + ei * ei
        if first:
            p_x[i] = px
            p_e[i] = pe
        else:
            p_x[i] = beta * p_x[i] + new * px
            p_e[i] = beta * p_e[i] + new * pe
        mu_i = mu0 / (p_x[i] + c * p_e[i] + eps)
        spec_e[i] = _step_times_conj_x_times_e(mu_i, xr, xi, er, ei)
    np.fft.irfft(spec_e, 2 * n_taps, out=buf)
    for j in range(n_taps):
        state[w0 + j] += buf[j]
    state[1] += 1.0
    _fblms_shift(state, n_taps)


@cached_kernel()
def _fblms_shift(state, n_taps):
    """Move the block's inputs into the previous-block half of the input buffer."""
    x0 = _HEADER + n_taps
    state[x0 : x0 + n_taps] = state[x0 + n_taps : x0 + 2 * n_taps]


@cached_kernel()
def fblms_push(state, params, x, d):
    """Push one sample into the FBLMS identifier; return e' = d - s_hat * x.

    The weights change only when a block of L samples completes (then the FFT update runs).
    """
    n_taps = int(params[0])
    w0 = _HEADER
    x0 = w0 + n_taps
    e0 = x0 + 2 * n_taps
    pos = int(state[0])
    cur = x0 + n_taps + pos
    state[cur] = x
    y = 0.0
    for j in range(n_taps):
        y += state[w0 + j] * state[cur - j]
    e = d - y
    state[3] = e
    if state[2] == 0.0 and not abs(e) < DIVERGED_LEVEL:
        state[2] = 1.0
    state[e0 + pos] = e
    pos += 1
    if pos == n_taps:
        pos = 0
        if state[2] == 0.0:
            spec_x, spec_e, buf = fblms_work(n_taps)
            _fblms_update(state, params, spec_x, spec_e, buf)
        else:
            _fblms_shift(state, n_taps)
    state[0] = pos
    return e


@cached_kernel()
def accumulate_outputs(acc, weights, inputs, n_taps):
    """acc[t] += sum_k weights[k] inputs[L + t - k] (k = 0..L-1 in order) for t = 0..L-1.

    ``inputs`` holds the previous and the current block (2L samples in time order), so acc gets
    the current block's L FIR outputs. The loop over t is innermost (the L sums are independent
    and vectorise) and four k are added per pass over acc, left to right: each acc[t] is still
    summed term by term in the order of k, i.e. the numbers of a plain per-sample dot product.
    """
    head = n_taps - n_taps % 4
    for k in range(0, head, 4):
        wa = weights[k]
        wb = weights[k + 1]
        wc = weights[k + 2]
        wd = weights[k + 3]
        top = n_taps - k
        xa = inputs[top : top + n_taps]
        xb = inputs[top - 1 : top - 1 + n_taps]
        xc = inputs[top - 2 : top - 2 + n_taps]
        xd = inputs[top - 3 : top - 3 + n_taps]
        for t in range(n_taps):
            acc[t] = acc[t] + wa * xa[t] + wb * xb[t] + wc * xc[t] + wd * xd[t]
    for k in range(head, n_taps):
        wk = weights[k]
        xk = inputs[n_taps - k : 2 * n_taps - k]
        for t in range(n_taps):
            acc[t] += wk * xk[t]


@cached_kernel()
def _block_errors(state, n_taps, acc):
    """e'(n) = d(n) - sum_k w_k x(n-k) for the L samples of the completed block.

    The L outputs are accumulated in ``acc`` (length L) from 0.0 by ``accumulate_outputs``
    (each summed in the order of ``fblms_push``, so the same numbers). Sets the diverged flag
    if an e' is not below ``DIVERGED_LEVEL`` and the last e'.
    """
    w0 = _HEADER
    x0 = w0 + n_taps
    e0 = x0 + 2 * n_taps
    acc[:] = 0.0
    accumulate_outputs(acc, state[w0 : w0 + n_taps], state[x0 : x0 + 2 * n_taps], n_taps)
    errors = state[e0 : e0 + n_taps]
    for j in range(n_taps):
        errors[j] -= acc[j]
    for j in range(n_taps):
        if not abs(errors[j]) < DIVERGED_LEVEL:
            state[2] = 1.0
    state[3] = errors[n_taps - 1]


@cached_kernel(inline="always")
def fblms_push_deferred(state, params, x, d):
    """Push one sample into the FBLMS identifier without a per-sample model output.

    Same state, constants, weights and results as ``fblms_push``, for a caller that needs only
    the weights (the on-line secondary path model): d is kept in the error slots of the block,
    and when the block completes its L model outputs y(n) = sum_k w_k x(n-k) are formed at once
    (the same sums in the same order as ``fblms_push``, so the same numbers, but as L
    independent accumulations that vectorise), then e' = d - y and the usual update; the
    diverged flag and the last e' are set at the block end.
    """
    n_taps = int(params[0])
    pos = int(state[0])
    state[_HEADER + 2 * n_taps + pos] = x
    state[_HEADER + 3 * n_taps + pos] = d
    pos += 1
    if pos == n_taps:
        pos = 0
        _fblms_block_end(state, params)
    state[0] = pos


@cached_kernel()
def _fblms_block_end(state, params):
    n_taps = int(params[0])
    spec_x, spec_e, buf = fblms_work(n_taps)
    if state[2] == 0.0:
        _block_errors(state, n_taps, buf[n_taps:])
    if state[2] == 0.0:
        _fblms_update(state, params, spec_x, spec_e, buf)
    else:
        _fblms_shift(state, n_taps)


fblms_taps = model_taps


@cached_kernel()
def fblms_run(state, params, x, d):
    """Push whole arrays through the FBLMS identifier; return the modelling errors e'.

    The same numbers as ``fblms_push`` sample by sample (same state at every block end), but
    each whole block is done at once: its inputs and outputs copied in, its errors formed as in
    ``fblms_push_deferred`` (also once diverged: then with the frozen weights), the update run
    in buffers allocated once. A block started before the call, and the samples after the last
    whole block, go through ``fblms_push``.
    """
    n_taps = int(params[0])
    x_cur = _HEADER + 2 * n_taps
    e0 = x_cur + n_taps
    spec_x, spec_e, buf = fblms_work(n_taps)
    out = np.empty(x.size)
    n = 0
    while n < x.size and state[0] != 0.0:
        out[n] = fblms_push(state, params, x[n], d[n])
        n += 1
    while x.size - n >= n_taps:
        state[x_cur : x_cur + n_taps] = x[n : n + n_taps]
        state[e0 : e0 + n_taps] = d[n : n + n_taps]
        _block_errors(state, n_taps, buf[n_taps:])
        out[n : n + n_taps] = state[e0 : e0 + n_taps]
        if state[2] == 0.0:
            _fblms_update(state, params, spec_x, spec_e, buf)
        else:
            _fblms_shift(state, n_taps)
        n += n_taps
    while n < x.size:
        out[n] = fblms_push(state, params, x[n], d[n])
        n += 1
    return out


# ------------------------------------------------------------------ whole-record drivers
@dataclass(frozen=True)
class AdaptiveResult:
    """Outcome of an adaptive identification over a whole record.

    ``taps`` the final FIR estimate, ``error`` the modelling error e'(n) sample by sample,
    ``params`` the constants used (layout in the module docstring).
    """

    method: str
    taps: np.ndarray
    error: np.ndarray
    params: np.ndarray


def _check_record(x, d, taps: int) -> tuple[np.ndarray, np.ndarray]:
    x, d = check_record(x, d, taps)
    if not np.any(x):
        raise InputError("identification input is all zero")
    return x, d


def _check_converged(name: str, setting: str, w: np.ndarray, e: np.ndarray, d: np.ndarray) -> None:
    tail = e[-max(e.size // 10, 1) :]
    scale = np.sqrt(np.mean(d**2)) + 1e-300
    if (
        not np.all(np.isfinite(w))
        or not np.all(np.isfinite(tail))
        or np.sqrt(np.mean(tail**2)) > 10.0 * scale
    ):
        raise InputError(f"{name}: step size {setting} diverges (the modelling error blew up)")


def lms_identify(
    x: np.ndarray, d: np.ndarray, taps: int, mu_bar: float = 0.05, leakage: float = 0.0
) -> AdaptiveResult:
    """Identify an FIR path by time-domain LMS over a whole record (eq. 7.30).

    ``mu_bar`` is the normalised step: mu = mu_bar / (L P_x) with P_x the mean input power
    (stable for 0 < mu_bar < 2, eq. 7.21). Raises InputError if the identification diverges.
    """
    x, d = _check_record(x, d, taps)
    power = float(np.mean(x**2))
    params = lms_new_params(taps, mu_bar / (taps * power), leakage)
    state = lms_new_state(taps)
    e = lms_run(state, params, x, d)
    w = lms_taps(state, params)
    _check_converged("lms", f"mu_bar={mu_bar:g}", w, e, d)
    return AdaptiveResult("lms", w, e, params)


def fblms_identify(
    x: np.ndarray,
    d: np.ndarray,
    taps: int,
    mu0: float = 0.1,
    beta: float = 0.9,
    c: float = 0.0,
    eps: float = 1e-12,
) -> AdaptiveResult:
    """Identify an FIR path by constrained FBLMS over a whole record (eq. 7.31-7.35).

    ``mu0`` the dimensionless step (mu_i = mu0 / (P_x,i + c P_e,i + eps)); with c = 0 it equals
    normalised LMS with mu_bar = mu0 / 2. Raises InputError if the identification diverges.
    """
    x, d = _check_record(x, d, taps)
    params = fblms_new_params(taps, mu0, beta, c, eps)
    state = fblms_new_state(taps)
    e = fblms_run(state, params, x, d)
    w = fblms_taps(state, params)
    _check_converged("fblms", f"mu0={mu0:g}", w, e, d)
    return AdaptiveResult("fblms", w, e, params)
