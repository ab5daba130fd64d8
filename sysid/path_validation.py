"""Validation of an identified path on data it was not fitted to.

For every output:

- **held-out fit** 100 (1 - ||y - y_hat|| / ||y - mean y||) inside the band: for periodic
  data on the held-out periods' mean spectrum at the excited lines (Parseval: the in-band
  output fit of the steady-state response), otherwise in time on the held-out samples after a
  zero-phase 4th-order Butterworth band-pass of both (the model is valid in the band only);
- **residual whiteness**: the normalised autocorrelation r_e(tau), tau = 1..``LAGS``, against
  its 99 % band +-2.576 / sqrt(N), and the portmanteau statistic N sum r_e^2 against the 99 %
  point of chi^2(``LAGS``);
- **input-residual independence**: the normalised cross-correlation r_eu(tau),
  tau = -``LAGS``..``LAGS``, against the same band, and N r_eu^T R_u^+ r_eu against the 99 %
  point of chi^2(rank R_u) (Ljung, *System Identification*, 2nd ed. 1999, section 16.6).
  R_u is the normalised autocorrelation matrix of the input over those lags: a band-limited
  input makes neighbouring r_eu(tau) strongly correlated, and N sum r_eu^2 alone would then
  exceed its chi^2 point far more often than 1 % of the time. Its pseudo-inverse drops
  eigenvalues below ``RANK_TOL`` of the largest.

A test passes when its statistic is below its 99 % point. The residuals are e = y - y_hat over
the whole spectrum: at lines without excitation the model predicts nothing, so e is the noise.

Both residual tests assume white noise; measurement noise is coloured. Where a noise model can
be had from data the model was not judged on, the residual is first prewhitened by it
(Ljung, section 16.6): an AR(``NOISE_ORDER``) model A(q) e = eps fitted (Yule-Walker) to the
noise alone, from the residual of the identification data (time validation) or from the
period-to-period variation of the held-out periods (periodic validation, where the mean over
the periods holds the response and the deviations from it hold only the noise). The tests then
run on eps = A(q) e (and the input over the same samples); PATH.json names the noise model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, signal, stats

LAGS = 25
BAND_99 = 2.5758
RANK_TOL = 1e-6
NOISE_ORDER = 10


@dataclass(frozen=True)
class OutputValidation:
    """Validation of one output: ``fit_percent``; whiteness and cross-correlation statistics
    with their 99 % points; the correlations and their 99 % band (``band``); the noise model
    the residual was prewhitened with (``noise_model``: ``kind`` "ar" or "none", ``order``,
    ``source``)."""

    output: str
    fit_percent: float
    whiteness_statistic: float
    whiteness_limit: float
    cross_statistic: float
    cross_limit: float
    autocorrelation: np.ndarray
    cross_correlation: np.ndarray
    band: float
    noise_model: dict

    @property
    def passed(self) -> bool:
        """Both residual tests below their 99 % points."""
        return (self.whiteness_statistic <= self.whiteness_limit
                and self.cross_statistic <= self.cross_limit)

    def summary(self) -> dict:
        """The JSON form written to PATH.json ``validation``."""
        return {"output": self.output, "fit_percent": self.fit_percent,
                "whiteness": {"statistic": self.whiteness_statistic,
                              "limit_99": self.whiteness_limit,
                              "passed": self.whiteness_statistic <= self.whiteness_limit},
                "input_residual": {"statistic": self.cross_statistic,
                                   "limit_99": self.cross_limit,
                                   "passed": self.cross_statistic <= self.cross_limit},
                "lags": LAGS, "band_99": float(self.band), "noise_model": self.noise_model,
                "tests_passed": [name for name, ok in (
                    ("whiteness", self.whiteness_statistic <= self.whiteness_limit),
                    ("input_residual", self.cross_statistic <= self.cross_limit)) if ok],
                "passed": self.passed}


def _correlations(e, u):
    n = e.size
    e = e - e.mean()
    u = u - u.mean()
    scale_e = max(float(e @ e), np.finfo(float).tiny)
    scale_u = max(float(u @ u), np.finfo(float).tiny)
    auto = signal.correlate(e, e, mode="full", method="fft")[n : n + LAGS] / scale_e
    cross = (signal.correlate(e, u, mode="full", method="fft")[n - 1 - LAGS : n + LAGS]
             / np.sqrt(scale_e * scale_u))
    input_auto = signal.correlate(u, u, mode="full", method="fft")[n - 1 : n + 2 * LAGS]
    return auto, cross, linalg.toeplitz(input_auto / scale_u)


def noise_model(noise: np.ndarray, order: int = NOISE_ORDER) -> np.ndarray:
    """AR polynomial [1, a_1 .. a_p] of ``noise`` by Yule-Walker (A(q) noise is white)."""
    x = np.asarray(noise, float) - np.mean(noise)
    r = signal.correlate(x, x, mode="full", method="fft")[x.size - 1 : x.size + order] / x.size
    if r[0] <= 0:
        return np.ones(1)
    return np.r_[1.0, linalg.solve_toeplitz(r[:order], -r[1 : order + 1])]


def residual_tests(name: str, fit: float, e: np.ndarray, u: np.ndarray,
                   whitening: np.ndarray | None = None, source: str = "") -> OutputValidation:
    """The two residual tests of the module docstring for residual ``e`` and input ``u``,
    after prewhitening by the AR polynomial ``whitening`` (from ``noise_model``) if given;
    ``source`` says where the noise model came from."""
    e = np.asarray(e, float)
    u = np.asarray(u, float)
    described = {"kind": "none"}
    if whitening is not None and whitening.size > 1:
        skip = whitening.size - 1
        e = signal.lfilter(whitening, 1.0, e)[skip:]
        u = u[skip:]
        described = {"kind": "ar", "order": int(skip), "source": source}
    auto, cross, r_u = _correlations(e, u)
    n = e.size
    values, vectors = np.linalg.eigh(r_u)
    keep = values > RANK_TOL * values.max()
    projected = vectors[:, keep].T @ cross
    cross_statistic = n * float(np.sum(projected**2 / values[keep]))
    return OutputValidation(name, float(fit), float(n * np.sum(auto**2)),
                            float(stats.chi2.ppf(0.99, LAGS)), cross_statistic,
                            float(stats.chi2.ppf(0.99, int(np.count_nonzero(keep)))), auto, cross,
                            BAND_99 / np.sqrt(n), described)


def periodic_validation(names, u, y, fs_hz, period, model_response, band_hz):
    """Validate on whole periods (``u`` (n,), ``y`` (n_out, n), n a multiple of ``period``).

    ``model_response(f_hz)`` returns the model's FRF (n_out, n_f). With two periods or more
    the residual is prewhitened by the noise model of the period-to-period variation.
    """
    periods = u.size // period
    um = np.fft.rfft(u[: periods * period].reshape(periods, period), axis=-1)
    ym = np.fft.rfft(y[:, : periods * period].reshape(y.shape[0], periods, period), axis=-1)
    f = np.fft.rfftfreq(period, 1 / fs_hz)
    power = np.abs(um.mean(axis=0)) ** 2
    lines = (f >= band_hz[0]) & (f <= band_hz[1]) & (power >= 1e-4 * power.max())
    h = np.zeros((y.shape[0], f.size), complex)
    h[:, lines] = model_response(f[lines])
    error = ym - h[:, None, :] * um[None]
    error[:, :, 0] = 0
    results = []
    for o, name in enumerate(names):
        mean_error = error[o].mean(axis=0)[lines]
        mean_y = ym[o].mean(axis=0)[lines]
        fit = 100 * (1 - np.linalg.norm(mean_error) / np.linalg.norm(mean_y))
        e = np.fft.irfft(error[o], period, axis=-1).ravel()
        whitening = None
        if periods >= 2:
            block = y[o, : periods * period].reshape(periods, period)
            whitening = noise_model((block - block.mean(axis=0)).ravel())
        results.append(residual_tests(name, fit, e, u[: periods * period], whitening,
                                      "period-to-period variation"))
    return results


def time_validation(names, u, y, fs_hz, simulate, band_hz, start):
    """Validate on samples ``start:``; ``simulate(u)`` gives the model's outputs (n_out, n)
    over all of ``u`` (from rest). The residual is prewhitened by the noise model of the
    residual of samples ``:start`` (the identification data) when they are enough.

    ``band_hz`` (Hz) limits the fit to the band (None: the whole spectrum).
    """
    sos = (signal.butter(4, band_hz, btype="bandpass", fs=fs_hz, output="sos")
           if band_hz is not None else None)
    y_hat = np.atleast_2d(simulate(u))
    results = []
    for o, name in enumerate(names):
        residual = y[o] - y_hat[o]
        e = residual[start:]
        yb, eb = y[o][start:], e
        if sos is not None:
            yb, eb = signal.sosfiltfilt(sos, yb), signal.sosfiltfilt(sos, e)
        fit = 100 * (1 - np.linalg.norm(eb) / max(np.linalg.norm(yb - yb.mean()),
                                                  np.finfo(float).tiny))
        # the first tenth of the identification data may hold the start-up transient
        noise = residual[start // 10 : start]
        whitening = noise_model(noise) if noise.size > 20 * NOISE_ORDER else None
        results.append(residual_tests(name, fit, e, u[start:], whitening,
                                      "identification residual"))
    return results


def frf_plot_png(f_hz, h, std, model_h, names, band_hz, title: str) -> bytes:
    """Measured FRF (with +-2 std) and, unless ``model_h`` is None, the model's, per output;
    magnitude and phase, the band shaded."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for o, name in enumerate(names):
        color = f"C{o}"
        ax[0].semilogy(f_hz, np.abs(h[o]), ".", ms=3, color=color, label=f"{name} measured")
        ax[0].fill_between(f_hz, np.maximum(np.abs(h[o]) - 2 * std[o], 1e-300),
                           np.abs(h[o]) + 2 * std[o], color=color, alpha=0.15, lw=0)
        ax[1].plot(f_hz, np.degrees(np.angle(h[o])), ".", ms=3, color=color)
        if model_h is not None:
            ax[0].semilogy(f_hz, np.abs(model_h[o]), "-", lw=1, color=color,
                           label=f"{name} model")
            ax[1].plot(f_hz, np.degrees(np.angle(model_h[o])), "-", lw=1, color=color)
    for a in ax:
        a.axvspan(*band_hz, color="0.9", zorder=-1)
    ax[0].set_ylabel("|H|")
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].set_ylabel("phase (deg)")
    ax[1].set_xlabel("frequency (Hz); shaded: fitted band; band around points: +-2 std")
    fig.suptitle(title, fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buffer.getvalue()
