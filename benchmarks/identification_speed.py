"""Speed of the on-line identification kernels (sysid.adaptive) against padasip and numpy.

All run in this process on the same white-noise identification of the thesis's S(s), 256 taps.
Compiled kernels are warmed up first (numba cache); the best of 3 runs counts. Baselines:
padasip ``FilterLMS.run`` (its own vectorised-input loop) and a plain per-sample numpy LMS.
Last line: ``fblms_samples_per_s=... lms_samples_per_s=... speedup_vs_padasip=...
speedup_vs_numpy=...`` (speedups of the LMS kernel; FBLMS speedup vs padasip also printed).
"""

from __future__ import annotations

import time

import numpy as np
import padasip as pa
from scipy import signal

from sysid import adaptive
from sysid.reproduce import thesis_secondary_path

TAPS = 256


def _best_rate(fn, n, repeats=3):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n / best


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
    fblms_rate = _best_rate(fblms, n)
    lms_rate = _best_rate(lms, n)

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

    padasip_rate = _best_rate(padasip_lms, m, repeats=2)
    numpy_rate = _best_rate(numpy_lms, m, repeats=2)
    print(f"FBLMS  ({TAPS} taps, numba kernel): {fblms_rate:12.0f} samples/s")
    print(f"LMS    ({TAPS} taps, numba kernel): {lms_rate:12.0f} samples/s")
    print(f"padasip FilterLMS                 : {padasip_rate:12.0f} samples/s")
    print(f"numpy per-sample LMS loop         : {numpy_rate:12.0f} samples/s")
    print(f"FBLMS speedup vs padasip: {fblms_rate / padasip_rate:.1f}x")
    print(f"fblms_samples_per_s={fblms_rate:.0f} lms_samples_per_s={lms_rate:.0f}"
          f" speedup_vs_padasip={lms_rate / padasip_rate:.1f}"
          f" speedup_vs_numpy={lms_rate / numpy_rate:.1f}")


if __name__ == "__main__":
    main()
