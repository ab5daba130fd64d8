"""On-line identification of a multi-input multi-output FIR path: the FBLMS of
:mod:`sysid.adaptive` for n_in inputs and n_out outputs (same constants, same block update).

Multi-input multi-output FBLMS (``mfblms_*``: n_in inputs, n_out outputs, a path (i, j) of L
taps from input j to output i; the on-line identification of an n_err x n_cmd secondary path
by uncorrelated auxiliary noises, one per actuator)
    Each output's model error is shared by its paths: e'_i(n) = d_i(n) - sum_j s_hat_ij * x_j(n),
    and every path (i, j) is updated from it with its own input (the LMS gradient of
    sum_i e'_i^2: a path's update from d_i - s_hat_ij * x_j alone would treat the other
    inputs' contributions as unmodelled noise). Normalisation per input and bin:
    mu_ij,b = mu0 / (P_x,j,b + c P_e,i,b + eps) (with uncorrelated inputs the input correlation
    is diagonal across inputs, so each path converges like the single-input FBLMS, normalised
    step mu0 / 2).
    ``params`` (``MFBLMS_NPARAMS`` = 7): [0] L, [1] mu0, [2] beta, [3] c, [4] eps, [5] n_in,
    [6] n_out.
    ``state``: [0] pos, [1] blocks completed, [2] diverged flag, [3] largest |e'| of the last
    block; [4 : 4 + n_out n_in L] the weights, path (i, j) at 4 + (i n_in + j) L (the layout of
    an (n_out, n_in, L) taps array); then each input's last 2L samples (input j at
    X = 4 + n_out n_in L + 2 L j), each output's d / e' of the current block (L each), P_x per
    input (L + 1 bins each), P_e per output (L + 1 each).
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel
from sysid.adaptive import (
    _HEADER,
    DIVERGED_LEVEL,
    AdaptiveResult,
    _step_times_conj_x_times_e,
    accumulate_outputs,
)

MFBLMS_NPARAMS = 7


def mfblms_new_params(taps: int, n_in: int, n_out: int, mu0: float, beta: float = 0.9,
                      c: float = 0.0, eps: float = 1e-12) -> np.ndarray:
    """Return the multi-input FBLMS constants [L, mu0, beta, c, eps, n_in, n_out]."""
    return np.array([float(taps), float(mu0), float(beta), float(c), float(eps), float(n_in),
                     float(n_out)])


def mfblms_state_length(taps: int, n_in: int, n_out: int) -> int:
    """Length of a multi-input FBLMS state (layout in the module docstring)."""
    n_taps = int(taps)
    return (_HEADER + n_out * n_in * n_taps + 2 * n_taps * n_in + n_taps * n_out
            + (n_taps + 1) * (n_in + n_out))


@cached_kernel()
def mfblms_work(n_taps, n_in):
    """Return the scratch buffers of one block update (allocated once by ``mfblms_run``): the
    inputs' 2L-point spectra (n_in, L + 1), an output's error spectrum and a path's gradient
    spectrum (L + 1 each, complex), and a real 2L buffer (the padded errors, then a path's
    gradient; its first half first accumulates the model outputs)."""
    return (np.empty((n_in, n_taps + 1), dtype=np.complex128),
            np.empty(n_taps + 1, dtype=np.complex128), np.empty(n_taps + 1, dtype=np.complex128),
            np.empty(2 * n_taps))


@cached_kernel(inline="always")
def _mfblms_store(state, n_taps, n_in, n_out, x, d):
    """Store one sample (inputs x (n_in,), outputs d (n_out,)) in the block; return True when
    it completes the block (the block position is then back at 0)."""
    x0 = _HEADER + n_out * n_in * n_taps
    e0 = x0 + 2 * n_taps * n_in
    pos = int(state[0])
    for j in range(n_in):
        state[x0 + 2 * n_taps * j + n_taps + pos] = x[j]
    for i in range(n_out):
        state[e0 + n_taps * i + pos] = d[i]
    full = pos + 1 == n_taps
    state[0] = 0.0 if full else pos + 1.0
    return full


@cached_kernel()
def mfblms_push_deferred(state, params, x, d):
    """Push one sample (inputs x (n_in,), outputs d (n_out,)) into the multi-input FBLMS; at
    the end of a block its model errors are formed and the weights updated."""
    n_taps = int(params[0])
    n_in = int(params[5])
    if _mfblms_store(state, n_taps, n_in, int(params[6]), x, d):
        spectra, spec_e, grad_f, buf = mfblms_work(n_taps, n_in)
        _mfblms_block_end(state, params, spectra, spec_e, grad_f, buf)


@cached_kernel()
def _mfblms_block_end(state, params, spectra, spec_e, grad_f, buf):
    """The block's model errors, then (unless diverged) the update, then the input shift."""
    n_taps = int(params[0])
    n_in = int(params[5])
    n_out = int(params[6])
    x0 = _HEADER + n_out * n_in * n_taps
    if state[2] == 0.0:
        _mfblms_errors(state, n_taps, n_in, n_out, buf[:n_taps])
    if state[2] == 0.0:
        _mfblms_update(state, params, spectra, spec_e, grad_f, buf)
    for j in range(n_in):
        xj = x0 + 2 * n_taps * j
        state[xj : xj + n_taps] = state[xj + n_taps : xj + 2 * n_taps]


@cached_kernel()
def _mfblms_errors(state, n_taps, n_in, n_out, acc):
    """e'_i(n) = d_i(n) - sum_j sum_k w_ijk x_j(n - k) over the block (sums in that order).

    The block's L outputs of output i are accumulated in ``acc`` from 0.0, input by input, by
    ``sysid.adaptive.accumulate_outputs`` (vectorised, each still summed in the order (j, k)).
    """
    x0 = _HEADER + n_out * n_in * n_taps
    e0 = x0 + 2 * n_taps * n_in
    biggest = 0.0
    for i in range(n_out):
        acc[:] = 0.0
        for j in range(n_in):
            w = _HEADER + (i * n_in + j) * n_taps
            xj = x0 + 2 * n_taps * j
            accumulate_outputs(acc, state[w : w + n_taps], state[xj : xj + 2 * n_taps], n_taps)
        for t in range(n_taps):
            e = state[e0 + n_taps * i + t] - acc[t]
            state[e0 + n_taps * i + t] = e
            if not abs(e) < DIVERGED_LEVEL:
                state[2] = 1.0
            elif abs(e) > biggest:
                biggest = abs(e)
    state[3] = biggest


@cached_kernel()
def _mfblms_update(state, params, spectra, spec_e, grad_f, buf):
    n_taps = int(params[0])
    mu0 = params[1]
    beta = params[2]
    c = params[3]
    eps = params[4]
    n_in = int(params[5])
    n_out = int(params[6])
    x0 = _HEADER + n_out * n_in * n_taps
    e0 = x0 + 2 * n_taps * n_in
    px0 = e0 + n_taps * n_out
    pe0 = px0 + (n_taps + 1) * n_in
    first = state[1] == 0.0
    for j in range(n_in):
        np.fft.rfft(state[x0 + 2 * n_taps * j : x0 + 2 * n_taps * (j + 1)], out=spectra[j])
        for b in range(n_taps + 1):
            px = spectra[j, b].real ** 2 + spectra[j, b].imag ** 2
            slot = px0 + (n_taps + 1) * j + b
            state[slot] = px if first else beta * state[slot] + (1.0 - beta) * px
    for i in range(n_out):
        buf[:n_taps] = 0.0
        buf[n_taps:] = state[e0 + n_taps * i : e0 + n_taps * (i + 1)]
        np.fft.rfft(buf, out=spec_e)
        for b in range(n_taps + 1):
            pe = spec_e[b].real ** 2 + spec_e[b].imag ** 2
            slot = pe0 + (n_taps + 1) * i + b
            state[slot] = pe if first else beta * state[slot] + (1.0 - beta) * pe
        for j in range(n_in):
            for b in range(n_taps + 1):
                mu_b = mu0 / (state[px0 + (n_taps + 1) * j + b]
                              + c * state[pe0 + (n_taps + 1) * i + b] + eps)
                grad_f[b] = _step_times_conj_x_times_e(mu_b, spectra[j, b].real,
                                                       spectra[j, b].imag, spec_e[b].real,
                                                       spec_e[b].imag)
            np.fft.irfft(grad_f, 2 * n_taps, out=buf)
            w = _HEADER + (i * n_in + j) * n_taps
            for k in range(n_taps):
                state[w + k] += buf[k]
    state[1] += 1.0


@cached_kernel()
def mfblms_run(state, params, x, d):
    """Push whole (n, n_in) inputs and (n, n_out) outputs through the multi-input FBLMS: the
    same numbers as ``mfblms_push_deferred`` sample by sample, its block update run in buffers
    allocated once."""
    n_taps = int(params[0])
    n_in = int(params[5])
    n_out = int(params[6])
    spectra, spec_e, grad_f, buf = mfblms_work(n_taps, n_in)
    for n in range(x.shape[0]):
        if _mfblms_store(state, n_taps, n_in, n_out, x[n], d[n]):
            _mfblms_block_end(state, params, spectra, spec_e, grad_f, buf)


def _record(values, name: str) -> np.ndarray:
    array = np.ascontiguousarray(values, dtype=float)
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise InputError(f"{name}: expected an (n, channels) array, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name}: contains NaN or infinity")
    return array


def mfblms_identify(x, d, taps: int, mu0: float = 0.1, beta: float = 0.9, c: float = 0.0,
                    eps: float = 1e-12) -> AdaptiveResult:
    """Identify an n_out x n_in FIR path by the multi-input FBLMS over a whole record.

    ``x`` (n, n_in) the inputs (uncorrelated white commands, e.g. one noise per actuator),
    ``d`` (n, n_out) the outputs. Returns taps (n_out, n_in, L) and the in-sample model error
    d - S_hat * x (n, n_out) of the final taps. Raises InputError on bad records or if the
    identification diverges (the model error larger than ten times the outputs).
    """
    x = _record(x, "x")
    d = _record(d, "d")
    if x.shape[0] != d.shape[0]:
        raise InputError(f"d: has {d.shape[0]} samples, x has {x.shape[0]}")
    if isinstance(taps, bool) or not isinstance(taps, int) or not 2 <= taps <= x.shape[0] // 2:
        raise InputError(f"taps: must be an integer in [2, n/2], got {taps!r}")
    for j in range(x.shape[1]):
        if not np.any(x[:, j]):
            raise InputError(f"x: input {j} is all zero")
    n_in, n_out = x.shape[1], d.shape[1]
    params = mfblms_new_params(taps, n_in, n_out, mu0, beta, c, eps)
    state = np.zeros(mfblms_state_length(taps, n_in, n_out))
    mfblms_run(state, params, x, d)
    w = state[_HEADER : _HEADER + n_out * n_in * taps].reshape(n_out, n_in, taps).copy()
    error = d - np.stack([sum(scipy.signal.lfilter(w[i, j], [1.0], x[:, j]) for j in range(n_in))
                          for i in range(n_out)], axis=1)
    if (state[2] != 0.0 or not np.all(np.isfinite(w))
            or np.sqrt(np.mean(error**2)) > 10.0 * (np.sqrt(np.mean(d**2)) + 1e-300)):
        raise InputError(f"mfblms: step size mu0={mu0:g} diverges (the modelling error blew up)")
    return AdaptiveResult("mfblms", w, error, params)
