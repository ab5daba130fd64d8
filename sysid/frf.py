"""Measured FRFs with their noise variance, restricted to the excited band.

Two estimators, chosen by the excitation:

- **Periodic** (a period given, or detected in the input): the record is cut into P whole
  periods of N samples, the first (transient) period is discarded, and so is each following
  one whose outputs still change markedly to the next (a lightly damped mode's transient can
  outlast one period; ``_transient_periods``); the DFTs of the others are averaged:
  U = mean U_m, Y = mean Y_m, H = Y / U. The noise (co)variances of the means are the spread
  over the periods divided by their number, and the variance of H follows to first
  order (Pintelon and Schoukens, *System Identification*, 2nd ed. 2012, section 2.4):
  var H = |H|^2 (var Y / |Y|^2 + var U / |U|^2 - 2 Re(cov(Y, U) / (Y conj U))).
  Only excited lines (input power at most ``EXCITED_DB`` below the strongest line and 10 times
  its own noise variance) are kept. No Welch segment is involved, so there is no leakage.
- **Local polynomial** (random excitation, the default): ``sysid.local_polynomial`` on the
  DFT of the whole record, which removes the leakage of the aperiodic record and gives the
  FRF's variance per line from the local residuals.
- **Welch** (random excitation with a Welch segment asked for): H1 of
  ``sysid.spectra.frf_estimates`` with the variance |H1|^2 (1 - gamma^2) / (n_d gamma^2)
  (Bendat and Piersol, *Random Data*, eq. 9.90), n_d the number of averages; the Hann window
  smears lightly damped resonances.

Without a band the excited band is found from the input spectrum: the lowest to the highest
excited line (periodic) or line/bin whose input power (local polynomial: the running mean of
|U(k)|^2 over ``SMOOTH_LINES`` lines) is within ``EXCITED_DB`` of its 99th percentile; the
local polynomial band then ends at ``DETERMINED_MARGIN`` times the highest frequency where the
running median of |H|^2 / var H - 1 (the largest over the outputs; E|H_hat|^2 = |H|^2 +
var H) is at least ``MIN_SNR``: above it
the FRF is below its own noise and holds nothing to fit (the band source is still
``detected``). A given band must lie inside Nyquist and be at least half covered by the
excited band.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

from seatbase.errors import InputError
from sysid.local_polynomial import DEGREE, HALF_WIDTH, lpm_frf
from sysid.spectra import frf_estimates

EXCITED_DB = 40.0
PERIODIC_MISMATCH = 0.1
MIN_PERIOD_SAMPLES = 16
TRANSIENT_RATIO = 2.0
SMOOTH_LINES = 101
MIN_SNR = 10.0
DETERMINED_MARGIN = 1.25


@dataclass(frozen=True)
class MeasuredFrf:
    """FRFs of one input to several outputs on the excited lines of a band.

    ``frequency_hz`` (n_f,); ``h`` (n_out, n_f) complex, output unit per input unit;
    ``variance`` (n_out, n_f): E|H_hat - H|^2 of each value; ``band_hz`` the band used and
    ``band_source`` ``"given"`` or ``"detected"``; ``estimator`` ``"periodic"``,
    ``"local-polynomial"`` or ``"welch"``;
    ``settings`` how it was computed (periods used, period_s, segment_s, ...).
    """

    frequency_hz: np.ndarray
    h: np.ndarray
    variance: np.ndarray
    band_hz: tuple[float, float]
    band_source: str
    estimator: str
    settings: dict = field(default_factory=dict)

    @property
    def std(self) -> np.ndarray:
        """Standard uncertainty of each FRF value (n_out, n_f)."""
        return np.sqrt(self.variance)


def periodicity_mismatch(u: np.ndarray, period: int) -> float:
    """||u[2N:] - u[N:-N]|| / ||u[N:]||: 0 for a signal of period N (first period ignored)."""
    later = u[period:]
    return float(np.linalg.norm(later[period:] - later[:-period]) /
                 max(np.linalg.norm(later - later.mean()), np.finfo(float).tiny))


def detect_period(u: np.ndarray) -> int | None:
    """Period of ``u`` in samples, or None if it is not periodic (3 periods at least).

    The candidate is the local maximum of the normalised autocorrelation that follows the first
    lag where it reaches 0.8 of its largest non-zero-lag value; it is accepted when
    ``periodicity_mismatch`` is below ``PERIODIC_MISMATCH``.
    """
    x = np.asarray(u, float) - np.mean(u)
    n = x.size
    if n < 3 * MIN_PERIOD_SAMPLES:
        return None
    spectrum = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(np.abs(spectrum) ** 2)[: n // 3 + 1]
    acf /= np.maximum(n - np.arange(acf.size), 1) * max(acf[0] / n, np.finfo(float).tiny)
    lags = np.arange(MIN_PERIOD_SAMPLES, acf.size)
    if lags.size == 0:
        return None
    peak = acf[lags].max()
    if peak < 0.5:
        return None
    lag = int(lags[np.argmax(acf[lags] >= 0.8 * peak)])
    while lag + 1 < acf.size and acf[lag + 1] > acf[lag]:
        lag += 1
    return lag if periodicity_mismatch(x, lag) < PERIODIC_MISMATCH else None


def check_band(band_hz, fs_hz: float, where: str) -> tuple[float, float]:
    """A user band as (low, high) Hz inside (0, fs/2); InputError naming ``where`` if not."""
    try:
        low, high = (float(v) for v in band_hz)
    except (TypeError, ValueError):
        raise InputError(f"{where}: --band must be two numbers F1,F2 in Hz") from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high < fs_hz / 2):
        raise InputError(f"{where}: --band {low:g},{high:g} Hz must lie inside 0-{fs_hz / 2:g}"
                         " Hz (the record's Nyquist frequency)")
    return low, high


def _choose_band(f_excited, band_hz, fs_hz, where):
    if f_excited.size < 2:
        raise InputError(f"{where}: the input excites fewer than 2 frequency lines")
    detected = (float(f_excited.min()), float(f_excited.max()))
    if band_hz is None:
        return detected, "detected"
    band = check_band(band_hz, fs_hz, where)
    overlap = min(band[1], detected[1]) - max(band[0], detected[0])
    if overlap < 0.5 * (band[1] - band[0]):
        raise InputError(f"{where}: --band {band[0]:g},{band[1]:g} Hz is not excited by the input"
                         f" (excited band {detected[0]:.4g}-{detected[1]:.4g} Hz)")
    return band, "given"


def _as_outputs(y) -> np.ndarray:
    y = np.asarray(y, float)
    return y[None, :] if y.ndim == 1 else y


def _transient_periods(um, ym) -> int:
    """How many of the periods after the first still hold a transient.

    Period m is transient while the energy of the change of the outputs' spectra to period
    m + 1 (on the excited lines) exceeds ``TRANSIENT_RATIO`` times the median change; at least
    three periods are kept.
    """
    power = np.abs(um.mean(axis=0)) ** 2
    lines = power >= power.max() * 10 ** (-EXCITED_DB / 10)
    change = np.sum(np.abs(np.diff(ym[:, :, lines], axis=1)) ** 2, axis=2)
    ratio = np.max(change / np.maximum(np.median(change, axis=1, keepdims=True),
                                       np.finfo(float).tiny), axis=0)
    dropped = 0
    while dropped < ratio.size and ym.shape[1] - dropped > 3 and ratio[dropped] > TRANSIENT_RATIO:
        dropped += 1
    return dropped


def periodic_frf(u, y, fs_hz: float, period: int, band_hz=None, where: str = "record",
                 periods: slice | None = None) -> MeasuredFrf:
    """Period-synchronous FRF of ``u`` to the rows of ``y`` (module docstring).

    Parameters
    ----------
    u : (n,) array
        Input; n must be a whole number of periods.
    y : (n,) or (n_out, n) array
        Outputs.
    fs_hz : float
        Sampling rate, Hz.
    period : int
        Period in samples.
    band_hz : (float, float), optional
        Band to keep, Hz; default the excited band.
    where : str
        File name for error messages.
    periods : slice, optional
        Which of the steady periods (after the transient ones) to average (default all), e.g.
        to hold some out.
    """
    u = np.asarray(u, float)
    y = _as_outputs(y)
    if y.shape[1] != u.size:
        raise InputError(f"{where}: input and outputs have different lengths")
    if u.size % period:
        raise InputError(f"{where}: the period ({period} samples, {period / fs_hz:g} s) does not"
                         f" divide the record ({u.size} samples)")
    total = u.size // period
    um = np.fft.rfft(u.reshape(total, period)[1:], axis=-1)
    ym = np.fft.rfft(y.reshape(y.shape[0], total, period)[:, 1:], axis=-1)
    settled = 1 + _transient_periods(um, ym)
    index = np.arange(settled, total)[periods or slice(None)]
    if index.size < 2:
        raise InputError(f"{where}: needs at least 2 periods after the transient ones, has"
                         f" {index.size} ({total} periods of {period / fs_hz:g} s, {settled}"
                         " transient)")
    um, ym = um[index - 1], ym[:, index - 1]
    m = index.size
    u_mean, y_mean = um.mean(axis=0), ym.mean(axis=1)
    du, dy = um - u_mean, ym - y_mean[:, None]
    var_u = np.sum(np.abs(du) ** 2, axis=0) / (m - 1) / m
    var_y = np.sum(np.abs(dy) ** 2, axis=1) / (m - 1) / m
    cov_yu = np.sum(dy * np.conj(du)[None], axis=1) / (m - 1) / m
    f = np.fft.rfftfreq(period, 1 / fs_hz)
    power = np.abs(u_mean) ** 2
    excited = (power >= power.max() * 10 ** (-EXCITED_DB / 10)) & (power >= 10 * var_u)
    excited &= (f > 0) & (f < fs_hz / 2)
    band, source = _choose_band(f[excited], band_hz, fs_hz, where)
    keep = excited & (f >= band[0]) & (f <= band[1])
    h = y_mean[:, keep] / u_mean[keep]
    var_h = np.abs(h) ** 2 * (var_y[:, keep] / np.abs(y_mean[:, keep]) ** 2
                              + var_u[keep] / power[keep]
                              - 2 * np.real(cov_yu[:, keep] / (y_mean[:, keep]
                                                                * np.conj(u_mean[keep]))))
    settings = {"period_s": period / fs_hz, "period_samples": period, "periods_total": total,
                "transient_periods": settled, "periods_used": [int(i) for i in index],
                "lines": int(np.count_nonzero(keep))}
    return MeasuredFrf(f[keep], h, np.maximum(var_h, np.finfo(float).tiny), band, source,
                       "periodic", settings)


def welch_frf(u, y, fs_hz: float, band_hz=None, segment_s: float | None = None,
              where: str = "record") -> MeasuredFrf:
    """Welch H1 of ``u`` to the rows of ``y`` on the excited band, with its variance."""
    u = np.asarray(u, float)
    y = _as_outputs(y)
    estimates = [frf_estimates(u, row, fs_hz, segment_s) for row in y]
    first = estimates[0]
    f, gxx = first.frequency_hz, first.psd_input
    level = np.percentile(gxx[1:], 99)
    excited = (gxx >= level * 10 ** (-EXCITED_DB / 10)) & (f > 0) & (f < fs_hz / 2)
    band, source = _choose_band(f[excited], band_hz, fs_hz, where)
    keep = excited & (f >= band[0]) & (f <= band[1])
    n_d = first.settings["averages"]
    h = np.array([e.h1[keep] for e in estimates])
    coh = np.clip(np.array([e.coherence[keep] for e in estimates]), 1e-6, 1 - 1e-12)
    var_h = np.abs(h) ** 2 * (1 - coh) / (n_d * coh)
    settings = {**first.settings, "lines": int(np.count_nonzero(keep))}
    return MeasuredFrf(f[keep], h, np.maximum(var_h, np.finfo(float).tiny), band, source,
                       "welch", settings)


def local_polynomial_frf(u, y, fs_hz: float, band_hz=None, where: str = "record"
                         ) -> MeasuredFrf:
    """Local polynomial FRF of ``u`` to the rows of ``y`` on the excited band, with its
    variance (module docstring)."""
    u = np.asarray(u, float)
    y = _as_outputs(y)
    f, h, var_h, _, power = lpm_frf(u, y, fs_hz)
    level = ndimage.uniform_filter1d(power, SMOOTH_LINES, mode="nearest")
    excited = level >= np.percentile(level, 99) * 10 ** (-EXCITED_DB / 10)
    if band_hz is None:
        snr = ndimage.median_filter(np.max(np.abs(h) ** 2 / var_h, axis=0), SMOOTH_LINES,
                                    mode="nearest")
        determined = np.flatnonzero(excited & (snr >= 1 + MIN_SNR))
        if determined.size:
            excited &= f <= min(DETERMINED_MARGIN * f[determined[-1]], f[excited].max())
    band, source = _choose_band(f[excited], band_hz, fs_hz, where)
    keep = excited & (f >= band[0]) & (f <= band[1])
    settings = {"degree": DEGREE, "half_width_lines": HALF_WIDTH, "resolution_hz": fs_hz / u.size,
                "lines": int(np.count_nonzero(keep))}
    return MeasuredFrf(f[keep], h[:, keep], var_h[:, keep], band, source, "local-polynomial",
                       settings)


def measured_frf(u, y, fs_hz: float, band_hz=None, period_s: float | None = None,
                 segment_s: float | None = None, where: str = "record",
                 periods: slice | None = None) -> MeasuredFrf:
    """The FRF by the estimator the excitation calls for (module docstring).

    ``period_s`` (s) forces the periodic estimator and must be a whole number of samples that
    divides the record; without it a period is looked for in ``u`` (``detect_period``) and,
    when one is found, the leading samples beyond a whole number of periods are dropped.
    Random excitation gets the local polynomial estimator, or Welch when ``segment_s`` (s,
    the Welch segment) is given.
    """
    u = np.asarray(u, float)
    y = _as_outputs(y)
    if y.shape[1] != u.size:
        raise InputError(f"{where}: input and outputs have different lengths")
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(y))):
        raise InputError(f"{where}: input or output contains NaN or infinity")
    if period_s is not None:
        period = period_s * fs_hz
        if not (np.isfinite(period) and abs(period - round(period)) <= 1e-6 * period
                and round(period) >= MIN_PERIOD_SAMPLES):
            raise InputError(f"{where}: --period-s {period_s:g} is not a whole number (>= 16)"
                             f" of samples at {fs_hz:g} Hz")
        return periodic_frf(u, y, fs_hz, round(period), band_hz, where, periods)
    period = detect_period(u)
    if period is not None and u.size // period >= 3:
        start = u.size % period
        estimate = periodic_frf(u[start:], y[:, start:], fs_hz, period, band_hz, where, periods)
        return MeasuredFrf(estimate.frequency_hz, estimate.h, estimate.variance,
                           estimate.band_hz, estimate.band_source, estimate.estimator,
                           {**estimate.settings, "period_source": "detected",
                            "leading_samples_dropped": start})
    if segment_s is not None:
        return welch_frf(u, y, fs_hz, band_hz, segment_s, where)
    return local_polynomial_frf(u, y, fs_hz, band_hz, where)
