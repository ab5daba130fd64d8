"""The optimum beside each result: what the best causal linear feedforward filter from the base
(reference) accelerometer would reach on the same run's signals.

With the reference x (the base accelerometer, with its sensor noise), the uncontrolled error
d and the plant's secondary path S, the filtered reference is r = S x, and the best causal FIR
w of ``BOUND_TAPS`` taps minimises ||d + R w||^2 over the evaluation window (R the convolution
matrix of r, filled with r before the window): the Wiener solution by least squares
(``scipy.linalg.lstsq``). The residual e = d + R w, measured at each target exactly as the
controller's attenuation is (:func:`design.metrics.attenuation_db`), gives ``bound_db``. It is
the bound of any linear time-invariant feedforward controller on that window; a controller that
beats it by more than the estimation noise means S or the window is wrong.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

from design import metrics
from design.benchmark.record import frequency_key

BOUND_TAPS = 256


def wiener_residual(d: np.ndarray, r: np.ndarray, lo: int, hi: int,
                    taps: int = BOUND_TAPS) -> np.ndarray:
    """e = d + R w on [lo, hi) with the least-squares causal FIR w of ``taps`` taps."""
    lags = np.arange(lo, hi)[:, None] - np.arange(taps)[None, :]
    conv = np.where(lags >= 0, r[np.clip(lags, 0, None)], 0.0)
    w = scipy.linalg.lstsq(conv, -d[lo:hi], lapack_driver="gelsy", check_finite=False)[0]
    return d[lo:hi] + conv @ w


def bound_db(scenario, plant, exc, off: np.ndarray, reference: np.ndarray,
             secondary_taps: dict[str, np.ndarray], switch_on: int) -> dict:
    """``bound_db[sensor][target]`` for every sensor with a known S (see the module docstring).

    ``secondary_taps`` maps a sensor to the FIR of S (command -> that sensor); the windows are
    those of the record (the last ``evaluate_s`` of each segment, after switch-on).
    """
    fs = plant.fs_hz
    broadband = scenario.broadband_band_hz is not None
    nwin = int(scenario.evaluate_s * fs)
    out: dict[str, dict[str, float]] = {}
    for sensor, taps in secondary_taps.items():
        c = plant.sensor_index(sensor)
        r = scipy.signal.lfilter(np.asarray(taps, dtype=float), [1.0], reference)
        out[sensor] = {}
        for seg, (lo, hi) in zip(scenario.segments, exc.segment_bounds, strict=True):
            w0 = max(hi - nwin, lo, switch_on)
            residual = wiener_residual(off[:, c], r, w0, hi)
            for f in seg.frequencies_hz:
                out[sensor][frequency_key(f)] = metrics.attenuation_db(
                    off[w0:hi, c], residual, fs, f, broadband)
    return out
