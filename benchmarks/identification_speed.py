"""Speed of the on-line identification kernels (sysid.adaptive) against padasip, adafilt, numpy.

All run in this process; compiled kernels are warmed up first (numba cache); the best of 3 runs
counts (ours and adafilt timed alternately). Baselines: padasip ``FilterLMS.run`` (its own
vectorised-input loop), a plain per-sample numpy LMS, and adafilt's ``FastBlockLMSFilter``
(the same constrained, power-normalised overlap-save FBLMS with numpy FFTs, driven block by
block: ``filt`` then ``adapt``).

FBLMS against adafilt: the same problem for both, a known 256-tap FIR (the thesis's S(s)
impulse response, truncated) identified from white input (std 0.01) with white output noise
(40 dB below the output), 256 taps, block 256, 2 000 000 samples. Both run the same step
(normalised mu0 = 0.1 of eq. 7.34 with c = 0, i.e. adafilt's ``stepsize``), the same power
smoothing (beta = adafilt's ``power_averaging`` = 0.9) and the same power floor (1e-5): the
comparison is at equal final misalignment ||w - w_true||^2 / ||w_true||^2 (dB), both printed
(the two algorithms differ only in the first block's power estimate and in how the block's
model output is formed: adafilt's by an overlap-save FFT, ours by direct sums).

Printed lines: ``fblms_vs_adafilt=...x misalignment_fblms_db=... misalignment_adafilt_db=...``
and last ``fblms_samples_per_s=... lms_samples_per_s=... speedup_vs_padasip=...
speedup_vs_numpy=...`` (speedups of the LMS kernel; FBLMS speedup vs padasip also printed).
"""

from __future__ import annotations

import time

import adafilt
import numpy as np
import padasip as pa
from scipy import signal

from sysid import adaptive
from sysid.reproduce import misalignment_db, thesis_secondary_path

TAPS = 256
FBLMS_STEP = 0.1
FBLMS_BETA = 0.9
POWER_FLOOR = 1e-5
NOISE_DB = -40.0


def _best_rate(fn, n, repeats=3):
    best = np.inf
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        best = min(best, time.perf_counter() - t0)
    return n / best, result


def _fir_problem(n: int, seed: int = 0):
    """(x, d, w_true): white input through a known 256-tap FIR plus white output noise."""
    b, a = thesis_secondary_path()
    w_true = signal.lfilter(b, a, np.r_[1.0, np.zeros(TAPS - 1)])
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 1e-2, n)
    clean = signal.lfilter(w_true, [1.0], x)
    noise = rng.normal(0.0, np.std(clean) * 10 ** (NOISE_DB / 20), n)
    return x, clean + noise, w_true


def _fblms_ours(x, d):
    state = adaptive.fblms_new_state(TAPS)
    params = adaptive.fblms_new_params(TAPS, FBLMS_STEP, FBLMS_BETA, 0.0, POWER_FLOOR)
    adaptive.fblms_run(state, params, x, d)
    return adaptive.fblms_taps(state, params)


def _fblms_adafilt(x, d):
    filt = adafilt.FastBlockLMSFilter(TAPS, TAPS, stepsize=FBLMS_STEP,
                                      power_averaging=FBLMS_BETA, epsilon_power=POWER_FLOOR)
    for k in range(0, x.size - x.size % TAPS, TAPS):
        xb = x[k : k + TAPS]
        filt.adapt(xb, d[k : k + TAPS] - filt.filt(xb))
    return filt.w


def fblms_against_adafilt(n: int = 2_000_000, repeats: int = 3):
    """(ours samples/s, adafilt samples/s, ours misalignment dB, adafilt misalignment dB).

    The two are timed alternately (ours, adafilt, ours, ...) so that both see the same load of
    a shared machine; the best of ``repeats`` runs of each counts.
    """
    x, d, w_true = _fir_problem(n)
    _fblms_ours(x[:4096], d[:4096])
    ours_rate = ada_rate = 0.0
    for _ in range(repeats):
        rate, ours_w = _best_rate(lambda: _fblms_ours(x, d), n, repeats=1)
        ours_rate = max(ours_rate, rate)
        rate, ada_w = _best_rate(lambda: _fblms_adafilt(x, d), n, repeats=1)
        ada_rate = max(ada_rate, rate)
    return ours_rate, ada_rate, misalignment_db(ours_w, w_true), misalignment_db(ada_w, w_true)


def main() -> None:
    b, a = thesis_secondary_path()
    rng = np.random.default_rng(0)
    n = 2_000_000
    x = rng.normal(0, 1e-2, n)
    d = signal.lfilter(b, a, x)
    mu = 0.05 / (TAPS * 1e-4)

    def fblms():
        adaptive.fblms_run(adaptive.fblms_new_state(TAPS), adaptive.fblms_new_params(TAPS, 0.1,
                           0.99, 1.0), x, d)

    def lms():
        adaptive.lms_run(adaptive.lms_new_state(TAPS), adaptive.lms_new_params(TAPS, mu), x, d)

    adaptive.fblms_run(adaptive.fblms_new_state(TAPS), adaptive.fblms_new_params(TAPS, 0.1),
                       x[:4096], d[:4096])
    adaptive.lms_run(adaptive.lms_new_state(TAPS), adaptive.lms_new_params(TAPS, mu),
                     x[:4096], d[:4096])
    fblms_rate, _ = _best_rate(fblms, n)
    lms_rate, _ = _best_rate(lms, n)

    m = 20_000
    xs, ds = x[:m], d[:m]
    regressors = pa.input_from_history(np.r_[np.zeros(TAPS - 1), xs], TAPS)[:, ::-1]

    def padasip_lms():
        pa.filters.FilterLMS(n=TAPS, mu=mu, w="zeros").run(ds, regressors)

    def numpy_lms():
        w = np.zeros(TAPS)
        buf = np.zeros(TAPS)
        for k in range(m):
            buf[1:] = buf[:-1]
            buf[0] = xs[k]
            e = ds[k] - w @ buf
            w += mu * e * buf

    padasip_rate, _ = _best_rate(padasip_lms, m, repeats=2)
    numpy_rate, _ = _best_rate(numpy_lms, m, repeats=2)
    ours, ada, mis_ours, mis_ada = fblms_against_adafilt()
    print(f"FBLMS  ({TAPS} taps, numba kernel): {fblms_rate:12.0f} samples/s")
    print(f"LMS    ({TAPS} taps, numba kernel): {lms_rate:12.0f} samples/s")
    print(f"padasip FilterLMS                 : {padasip_rate:12.0f} samples/s")
    print(f"numpy per-sample LMS loop         : {numpy_rate:12.0f} samples/s")
    print(f"FBLMS on the FIR problem (ours)   : {ours:12.0f} samples/s, {mis_ours:.1f} dB")
    print(f"adafilt FastBlockLMSFilter        : {ada:12.0f} samples/s, {mis_ada:.1f} dB")
    print(f"FBLMS speedup vs padasip: {fblms_rate / padasip_rate:.1f}x")
    print(f"fblms_vs_adafilt={ours / ada:.2f}x misalignment_fblms_db={mis_ours:.2f}"
          f" misalignment_adafilt_db={mis_ada:.2f}")
    print(f"fblms_samples_per_s={fblms_rate:.0f} lms_samples_per_s={lms_rate:.0f}"
          f" speedup_vs_padasip={lms_rate / padasip_rate:.1f}"
          f" speedup_vs_numpy={lms_rate / numpy_rate:.1f}")


if __name__ == "__main__":
    main()
