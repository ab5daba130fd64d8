"""The optimum beside each result: what the best causal linear feedforward filter from the base
(reference) signal would reach on the same run's signals.

With the reference x, the uncontrolled error d and the plant's secondary path S, the filtered
reference is r = S x, and the best causal FIR w of ``BOUND_TAPS`` taps minimises
||d + R w||^2 (R the convolution matrix of r): the Wiener solution by least squares (normal
equations with a ridge of ``RIDGE`` times the mean diagonal, for the rank-deficient case of a
tonal reference). Two filters are fitted per target and the better one counts (each is a
realisable causal filter, so the better one is still at most the optimum): the least-squares
filter over the whole band, and the one fitted to d and r band-passed to ``BAND_HZ`` around the
target (``scipy.signal.sosfiltfilt``, the same filter on both, so the relation e = d + R w is
kept): the best filter for that target's band rather than a compromise over the spectrum (a
narrow-band controller needs the right response at its target only). The reference
is the base motion the plant really sees (the table's, on the validated rig twin), without the
accelerometer's noise: a narrow-band controller does
not filter the measured base but synthesises noise-free sines at its targets, so the noisy
accelerometer would not bound it, while the noise-free base bounds both kinds. The residual
e = d + R w, measured at each target exactly as the controller's attenuation is
(:func:`design.metrics.attenuation_db`), gives two numbers per sensor and target:

- ``bound_db``: w fitted in the evaluation window itself, the optimum of any linear
  time-invariant feedforward filter on those very signals: an upper bound. For a pure tone it
  also cancels the sensor noise's component at the target, and is then very large (a tone
  through a linear plant can be cancelled completely; only non-stationarity or non-linearity
  limits it).
- ``bound_out_of_sample_db``: w fitted on the part of the segment before the window (after
  ``SETTLE_S``; in-sample when that part is shorter than ``MIN_TRAIN_S``) and applied in the
  window: what a fixed filter fitted on earlier data reaches, limited by the sensor noise at the
  target. An adaptive narrow-band controller tracks within its bandwidth (it acts as a feedback
  notch at the error sensor) and can beat this number; it cannot beat ``bound_db`` by more than
  the estimation noise unless S or the window is wrong.

The bound assumes a linear plant that S describes. On the validated rig twin (friction and
backlash in the suspension, S identified by white noise at another amplitude than the tone's)
it is not a bound: adaptive and feedback controllers, which correct on the error sensor, exceed
it at many targets. On linear plants (identified plants, thesis-sim, the ideal twin) no record
of the shipped suite exceeds it.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

from design import metrics
from design.benchmark.record import frequency_key
from seatbase.kernel_cache import cached_kernel

BOUND_TAPS = 256
RIDGE = 1e-8
BAND_HZ = 1.0           # half-width of the band around each target
SETTLE_S = 1.0          # start of the training part after the segment's start (transient)
MIN_TRAIN_S = 2.0       # a shorter training part: fit in the window itself


@cached_kernel()
def _normal_equations_kernel(padded, d, lo, hi, taps):
    """(G, c): G's upper triangle and c = R^T d (see :func:`_normal_equations`). Every sum runs
    in sample order from zero (four lags at a time, each its own sum), and
    G[j, k] = (G[j-1, k-1] + r[lo-j] r[lo-k]) - r[hi-j] r[hi-k]: the same floating-point
    operations, in the same order, as numpy's (non-BLAS) product of the lagged view and its
    vector form of the recursion, so the same numbers."""
    gram = np.empty((taps, taps))
    cross = np.empty(taps)
    width = hi - lo
    top = lo + taps
    j = 0
    while j + 4 <= taps:
        g0 = g1 = g2 = g3 = 0.0
        c0 = c1 = c2 = c3 = 0.0
        for n in range(width):
            y = padded[top + n]
            e = d[lo + n]
            x0 = padded[top - j + n]
            x1 = padded[top - j - 1 + n]
            x2 = padded[top - j - 2 + n]
            x3 = padded[top - j - 3 + n]
            g0 += x0 * y
            g1 += x1 * y
            g2 += x2 * y
            g3 += x3 * y
            c0 += x0 * e
            c1 += x1 * e
            c2 += x2 * e
            c3 += x3 * e
        gram[0, j], gram[0, j + 1], gram[0, j + 2], gram[0, j + 3] = g0, g1, g2, g3
        cross[j], cross[j + 1], cross[j + 2], cross[j + 3] = c0, c1, c2, c3
        j += 4
    for jj in range(j, taps):
        g = 0.0
        c = 0.0
        for n in range(width):
            x = padded[top - jj + n]
            g += x * padded[top + n]
            c += x * d[lo + n]
        gram[0, jj] = g
        cross[jj] = c
    for j in range(1, taps):
        a_j = padded[top - j]
        b_j = padded[hi + taps - j]
        for k in range(j, taps):
            gram[j, k] = (gram[j - 1, k - 1] + a_j * padded[top - k]) \
                - b_j * padded[hi + taps - k]
    return gram, cross


def _normal_equations(r: np.ndarray, d: np.ndarray, lo: int, hi: int,
                      taps: int) -> tuple[np.ndarray, np.ndarray]:
    """(R^T R, R^T d) of the convolution matrix R[n, k] = r[n - k], n in [lo, hi), without
    forming R: the first row by dot products, then G[j, k] = G[j-1, k-1] + r[lo-j] r[lo-k]
    - r[hi-j] r[hi-k] (r is zero before its start; compiled:
    :func:`_normal_equations_kernel`)."""
    padded = np.concatenate([np.zeros(taps), np.asarray(r, dtype=float)])
    gram, cross = _normal_equations_kernel(padded, np.ascontiguousarray(d, dtype=float),
                                           int(lo), int(hi), int(taps))
    upper = np.triu(gram)
    return upper + np.triu(gram, 1).T, cross


def wiener_residual(d: np.ndarray, r: np.ndarray, train: tuple[int, int],
                    window: tuple[int, int], taps: int = BOUND_TAPS,
                    band: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """e = d + R w on ``window`` with the least-squares causal FIR w of ``taps`` taps fitted
    on ``train`` (sample ranges [lo, hi)); ``band`` = (d, r) band-passed for the fit."""
    d_fit, r_fit = band if band is not None else (d, r)
    gram, cross = _normal_equations(r_fit, d_fit, *train, taps)
    gram[np.diag_indices(taps)] += RIDGE * max(float(np.trace(gram)) / taps, 1e-300)
    w = scipy.linalg.solve(gram, -cross, assume_a="pos", check_finite=False)
    lo, hi = window
    start = max(lo - taps + 1, 0)
    filtered = scipy.signal.lfilter(w, [1.0], r[start:hi])[lo - start:]
    return d[lo:hi] + filtered


def bound_db(scenario, plant, exc, off: np.ndarray, base_m_s2: np.ndarray,
             secondary_taps: dict[str, np.ndarray], switch_on: int) -> dict:
    """``{"bound_db": {sensor: {target: dB}}, "bound_out_of_sample_db": {...}}`` for every
    sensor with a known S (see the module docstring).

    ``base_m_s2`` is the base motion the plant really sees (noise-free), ``secondary_taps``
    maps a sensor to the FIR of S (command -> that sensor); the windows are those of the
    record (the last ``evaluate_s`` of each segment, after switch-on).
    """
    fs = plant.fs_hz
    broadband = scenario.random_base
    nwin = int(scenario.evaluate_s * fs)
    out: dict[str, dict[str, dict[str, float]]] = {"bound_db": {},
                                                    "bound_out_of_sample_db": {}}
    for sensor, taps in secondary_taps.items():
        c = plant.sensor_index(sensor)
        r = scipy.signal.lfilter(np.asarray(taps, dtype=float), [1.0], base_m_s2)
        for key in out:
            out[key][sensor] = {}
        for seg, (lo, hi) in zip(scenario.segments, exc.segment_bounds, strict=True):
            w0 = max(hi - nwin, lo, switch_on)
            train = (lo + int(SETTLE_S * fs), hi - nwin)
            if train[1] - train[0] < MIN_TRAIN_S * fs:
                train = (w0, hi)
            for f in seg.frequencies_hz:
                sos = scipy.signal.butter(2, [max(f - BAND_HZ, 0.05), f + BAND_HZ],
                                          btype="band", fs=fs, output="sos")
                band = (scipy.signal.sosfiltfilt(sos, off[:, c]), scipy.signal.sosfiltfilt(sos, r))
                for key, fit in (("bound_db", (w0, hi)), ("bound_out_of_sample_db", train)):
                    out[key][sensor][frequency_key(f)] = max(
                        metrics.attenuation_db(off[w0:hi, c],
                                               wiener_residual(off[:, c], r, fit, (w0, hi),
                                                               band=bands), fs, f, broadband)
                        for bands in (None, band))
    return out
