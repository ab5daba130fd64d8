"""Spectral analysis of recordings (thesis 4.2.2): PSD, H1/H2, coherence, transmissibility.

All estimates are Welch averages from ``scipy.signal`` (Hann window, 50 % overlap, linear
detrend per segment). H1 = G_xy / G_xx (unbiased by output noise), H2 = G_yy / G_yx (unbiased
by input noise), ordinary coherence eq. 4.3; transmissibility is |H1| between two accelerations.
Stepped-sine records (Excitation A/B) are analysed per step by a least-squares sine fit at the
known frequency, after discarding a settling part of each step.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import signal, stats

from seatbase.errors import InputError


@dataclass(frozen=True)
class FrfEstimate:
    """Welch-based spectra of one input/output pair; complex ``h1``/``h2``; PSDs in unit^2/Hz."""

    frequency_hz: np.ndarray
    h1: np.ndarray
    h2: np.ndarray
    coherence: np.ndarray
    psd_input: np.ndarray
    psd_output: np.ndarray
    settings: dict = field(default_factory=dict)

    @property
    def transmissibility(self) -> np.ndarray:
        """|H1| (output/input magnitude ratio)."""
        return np.abs(self.h1)


def default_segment_s(n_samples: int, fs_hz: float) -> float:
    """Default Welch segment: 10 s, or an eighth of the record if that is shorter."""
    return min(10.0, n_samples / fs_hz / 8.0)


def frf_estimates(
    x: np.ndarray, y: np.ndarray, fs_hz: float, segment_s: float | None = None
) -> FrfEstimate:
    """PSDs, H1, H2 and coherence of input ``x`` to output ``y`` sampled at ``fs_hz``.

    ``segment_s`` is the Welch segment length in seconds (default ``default_segment_s``);
    it must give at least 2 averages and 16 samples.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.shape != y.shape or x.ndim != 1:
        raise InputError("input and output channels must be 1-D of equal length")
    if segment_s is None:
        segment_s = default_segment_s(x.size, fs_hz)
    nperseg = round(segment_s * fs_hz)
    if not (np.isfinite(segment_s) and 16 <= nperseg <= x.size // 2):
        raise InputError(
            f"--segment-s {segment_s:g} must give 16 samples to half the record"
            f" ({x.size / fs_hz / 2:g} s)"
        )
    if not (np.any(x - x.mean()) and np.any(y - y.mean())):
        raise InputError("input or output channel is constant: no spectrum to estimate")
    kw = {"fs": fs_hz, "nperseg": nperseg, "noverlap": nperseg // 2, "window": "hann",
          "detrend": "linear"}
    f, gxx = signal.welch(x, **kw)
    _, gyy = signal.welch(y, **kw)
    _, gxy = signal.csd(x, y, **kw)
    _, coh = signal.coherence(x, y, **kw)
    tiny = np.finfo(float).tiny
    h1 = gxy / np.maximum(gxx, tiny)
    h2 = gyy / np.where(np.abs(gxy) > tiny, np.conj(gxy), tiny)
    settings = {"segment_s": nperseg / fs_hz, "nperseg": nperseg, "noverlap": nperseg // 2,
                "window": "hann", "detrend": "linear", "fs_hz": fs_hz,
                "averages": 1 + (x.size - nperseg) // (nperseg - nperseg // 2)}
    return FrfEstimate(f, h1, h2, coh, gxx, gyy, settings)


def sine_fit(y: np.ndarray, fs_hz: float, frequency_hz: float) -> complex:
    """Least-squares fit of a + b sin(w t) + c cos(w t) to ``y`` at the known frequency.

    The returned complex number has the sine's amplitude as magnitude and its phase (radians,
    relative to sin(w t) at the first sample) as angle.
    """
    t = np.arange(y.size) / fs_hz
    w = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    (b, c, _), *_ = np.linalg.lstsq(basis, y, rcond=None)
    # b sin + c cos = A sin(w t + phi) with A e^{j phi} = b + j c
    return complex(b, c)


def _steps(*keys: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges [start, stop) of runs where all key channels stay constant."""
    change = np.zeros(keys[0].size, bool)
    for k in keys:
        change[1:] |= np.diff(k) != 0
    starts = np.r_[0, np.flatnonzero(change)]
    stops = np.r_[starts[1:], keys[0].size]
    return list(zip(starts.tolist(), stops.tolist(), strict=True))


@dataclass(frozen=True)
class SteppedSine:
    """Per-step sine-fit transmissibility: one entry per step of a stepped-sine record."""

    frequency_hz: np.ndarray
    amplitude_mm: np.ndarray
    input_amplitude: np.ndarray
    output_amplitude: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray


def stepped_sine_transmissibility(
    x: np.ndarray,
    y: np.ndarray,
    fs_hz: float,
    frequency_hz: np.ndarray,
    amplitude_mm: np.ndarray | None = None,
    settle_fraction: float = 0.25,
) -> SteppedSine:
    """Sine-fit x and y over each step (runs of constant ``frequency_hz``/``amplitude_mm``).

    The first ``settle_fraction`` and the last 10 % of every step (fade and transients) are
    left out. Magnitude = |Y|/|X|, phase = angle(Y/X) in degrees.
    """
    if not 0 <= settle_fraction < 0.9:
        raise InputError(f"settle fraction must be in [0, 0.9), got {settle_fraction}")
    freq = np.asarray(frequency_hz, float)
    amp = np.zeros_like(freq) if amplitude_mm is None else np.asarray(amplitude_mm, float)
    rows = []
    for start, stop in _steps(freq, amp):
        n = stop - start
        a = start + int(settle_fraction * n)
        b = stop - n // 10
        f0 = freq[start]
        if f0 <= 0 or b - a < max(8, 2 * fs_hz / f0):
            continue
        px = sine_fit(x[a:b], fs_hz, f0)
        py = sine_fit(y[a:b], fs_hz, f0)
        if abs(px) == 0:
            continue
        ratio = py / px
        rows.append((f0, amp[start], abs(px), abs(py), abs(ratio), np.degrees(np.angle(ratio))))
    if not rows:
        raise InputError("no usable sine steps (need a frequency_hz channel, steps >= 2 cycles)")
    cols = np.array(rows).T
    return SteppedSine(*cols)


def amplitude_dependence(stepped: SteppedSine) -> list[dict]:
    """Excitation B summary: per frequency, the transmissibility at each amplitude and its spread.

    ``spread_percent`` = 100 (max - min) / mean of the magnitudes over the amplitudes: a
    linear seat gives ~0.
    """
    out = []
    for f0 in np.unique(stepped.frequency_hz):
        sel = stepped.frequency_hz == f0
        mags = stepped.magnitude[sel]
        out.append({
            "frequency_hz": float(f0),
            "amplitude_mm": stepped.amplitude_mm[sel].tolist(),
            "magnitude": mags.tolist(),
            "phase_deg": stepped.phase_deg[sel].tolist(),
            "spread_percent": float(100 * (mags.max() - mags.min()) / mags.mean()),
        })
    return out


def phase_confidence_deg(x: np.ndarray, y: np.ndarray, fs_hz: float, frequencies_hz,
                         confidence: float = 0.95) -> dict:
    """Half-width (deg) of the ``confidence`` interval of the phase of H1 at each frequency.

    Bendat and Piersol, *Random Data* (4th ed.), eq. 9.52: the standard deviation of the
    phase of an H1 estimate is sqrt(1 - gamma^2) / (|gamma| sqrt(2 n_d)) rad, with gamma^2 the
    coherence and n_d the number of averages; n_d is counted without the Welch overlap (the
    overlapping segments are not independent), which errs on the wide side. Returns
    ``frequency_hz``, ``phase_uncertainty_deg``, ``coherence``, ``averages``, ``confidence``.
    """
    estimate = frf_estimates(x, y, fs_hz)
    nperseg = estimate.settings["nperseg"]
    averages = max(np.asarray(x).size // nperseg, 1)
    z = float(stats.norm.ppf(0.5 + 0.5 * confidence))
    bins = [int(np.argmin(np.abs(estimate.frequency_hz - f))) for f in frequencies_hz]
    gamma2 = np.clip(estimate.coherence[bins], 1e-12, 1.0)
    sigma = np.sqrt(1.0 - gamma2) / (np.sqrt(gamma2) * np.sqrt(2.0 * averages))
    return {"frequency_hz": [float(f) for f in frequencies_hz],
            "phase_uncertainty_deg": [float(v) for v in np.degrees(z * sigma)],
            "coherence": [float(g) for g in gamma2], "averages": int(averages),
            "confidence": float(confidence)}
