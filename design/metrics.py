"""Benchmark metrics: tone attenuation, ISO 2631-1 Wk weighting, r.m.s. and VDV, settling time.

Wk (ISO 2631-1 Annex A): the digital weighting of :mod:`sysid.iso2631` (bilinear, pre-warped
corners; within 1.4 % of the analog magnitude over 0.5-80 Hz at 1 kHz, tested there).

Attenuation at a tone: the amplitude of a least-squares sine/cosine fit at the exact target
frequency over a steady window, uncontrolled against controlled: 20 log10(A_off / A_on).
Broadband attenuation at a frequency: the ratio of Welch spectra averaged over +-1 Hz.

Peak attenuation at a tone (the thesis's way, chapters 6 and 8): the drop of the spectral peak
at the target in the power spectrum (Hann window, "spectrum" scaling, so a tone's peak does
not depend on the window length) of a stable period, uncontrolled against controlled; the peak
is the largest line within +-max(0.25 Hz, 2 / T) of the target, so a residual below the noise
floor counts as the floor, as it does in the thesis's spectra.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.ndimage
import scipy.signal

from seatbase.errors import InputError
from sysid import iso2631


def comfort_filter(acceleration, fs_hz: float, name: str = "Wk") -> np.ndarray:
    """The acceleration weighted by :mod:`sysid.iso2631`'s digital weighting ``name``, from rest.

    Parameters
    ----------
    acceleration : array_like
        1-D acceleration (m/s^2, or rad/s^2 for a rotational weighting).
    fs_hz : float
        Sampling rate in Hz (above twice the weighting's band limit).
    name : str, optional
        The weighting (``Wk``, ``Wd``, ``We``, ...).

    Returns
    -------
    np.ndarray
        The weighted acceleration a_w, same length and unit.

    Raises
    ------
    InputError
        If ``name`` is unknown or ``fs_hz`` too low (:func:`sysid.iso2631.sos`).
    """
    return scipy.signal.sosfilt(iso2631.sos(name, fs_hz), np.asarray(acceleration, dtype=float))


def rms(x) -> float:
    """Root mean square.

    Parameters
    ----------
    x : array_like
        Samples, any unit.

    Returns
    -------
    float
        The r.m.s. sqrt(mean(x^2)) in the unit of ``x``; NaN for no samples.
    """
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


def vdv(acceleration_m_s2, fs_hz: float) -> float:
    """Vibration dose value (integral of a^4 dt)^(1/4) in m/s^1.75 (rectangle rule).

    Parameters
    ----------
    acceleration_m_s2 : array_like
        (Weighted) acceleration in m/s^2.
    fs_hz : float
        Sampling rate in Hz.

    Returns
    -------
    float
        The VDV in m/s^1.75.
    """
    a = np.asarray(acceleration_m_s2, dtype=float)
    return float((np.sum(a**4) / fs_hz) ** 0.25)


def tone_amplitude(x, fs_hz: float, frequency_hz: float) -> float:
    """Amplitude of the least-squares sine/cosine (plus offset) fit at ``frequency_hz``.

    Parameters
    ----------
    x : array_like
        Samples, any unit.
    fs_hz : float
        Sampling rate in Hz.
    frequency_hz : float
        The tone's frequency in Hz.

    Returns
    -------
    float
        The amplitude sqrt(a_sin^2 + a_cos^2), in the unit of ``x``.
    """
    x = np.asarray(x, dtype=float)
    t = np.arange(x.size) / fs_hz
    w = 2 * np.pi * frequency_hz
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(math.hypot(coef[0], coef[1]))


def attenuation_db(off, on, fs_hz: float, frequency_hz: float, broadband: bool = False) -> float:
    """Attenuation (dB, positive = reduced) of ``on`` against ``off`` at ``frequency_hz``.

    Parameters
    ----------
    off : array_like
        Uncontrolled signal over a steady window.
    on : array_like
        Controlled signal, same unit.
    fs_hz : float
        Sampling rate in Hz.
    frequency_hz : float
        The frequency in Hz.
    broadband : bool, optional
        Ratio of Welch spectra (segments of up to 4 s) averaged over +-1 Hz instead of the
        tone amplitudes (module docstring).

    Returns
    -------
    float
        20 log10(A_off / A_on), or 10 log10 of the band power ratio, in dB.
    """
    if broadband:
        nper = int(min(len(off), 4 * fs_hz))
        f, p_off = scipy.signal.welch(off, fs=fs_hz, nperseg=nper)
        _, p_on = scipy.signal.welch(on, fs=fs_hz, nperseg=nper)
        band = np.abs(f - frequency_hz) <= 1.0
        return float(10 * np.log10(np.mean(p_off[band]) / max(np.mean(p_on[band]), 1e-300)))
    a_off = tone_amplitude(off, fs_hz, frequency_hz)
    a_on = tone_amplitude(on, fs_hz, frequency_hz)
    return float(20 * np.log10(a_off / max(a_on, 1e-300)))


def spectral_peak(x, fs_hz: float, frequency_hz: float) -> float:
    """Largest line (amplitude^2 / 2, Hann power spectrum) near ``frequency_hz`` (see module).

    Parameters
    ----------
    x : array_like
        Samples (at least two), any unit.
    fs_hz : float
        Sampling rate in Hz.
    frequency_hz : float
        The target frequency in Hz; the line is searched within +-max(0.25 Hz, 2 / T).

    Returns
    -------
    float
        The peak power, in the square of the unit of ``x``.

    Raises
    ------
    InputError
        If ``x`` has fewer than two samples or ``frequency_hz`` is outside the spectrum.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 2:
        raise InputError("spectral_peak: need at least two samples")
    f, p = scipy.signal.periodogram(x, fs=fs_hz, window="hann", scaling="spectrum",
                                    detrend="constant")
    half = max(0.25, 2.0 * fs_hz / x.size)
    band = np.abs(f - frequency_hz) <= half
    if not np.any(band):
        raise InputError(f"spectral_peak: {frequency_hz:g} Hz is outside the spectrum")
    return float(np.max(p[band]))


def peak_attenuation_db(off, on, fs_hz: float, frequency_hz: float) -> float:
    """Drop (dB, positive = reduced) of the spectral peak at ``frequency_hz``.

    ``off`` is the uncontrolled stable period, ``on`` the controlled one; lengths may differ.

    Parameters
    ----------
    off : array_like
        Uncontrolled signal.
    on : array_like
        Controlled signal, same unit.
    fs_hz : float
        Sampling rate in Hz.
    frequency_hz : float
        The target frequency in Hz.

    Returns
    -------
    float
        10 log10(P_off / P_on) of the peaks of :func:`spectral_peak`, in dB.

    Raises
    ------
    InputError
        As :func:`spectral_peak`.
    """
    p_off = spectral_peak(off, fs_hz, frequency_hz)
    p_on = spectral_peak(on, fs_hz, frequency_hz)
    return float(10 * np.log10(p_off / max(p_on, 1e-300)))


def attenuation_track(off, on, fs_hz: float, frequencies_hz, window_s: float = 1.0,
                      hop_s: float = 0.25) -> tuple[np.ndarray, np.ndarray]:
    """Sliding-window attenuation (dB) of the summed tone power; returns (t_s, dB).

    t_s is the window's end time relative to the start of the record.

    Parameters
    ----------
    off : array_like
        Uncontrolled signal.
    on : array_like
        Controlled signal, same unit and length.
    fs_hz : float
        Sampling rate in Hz.
    frequencies_hz : sequence of float
        The tones in Hz whose fitted powers are summed.
    window_s : float, optional
        Window length in s.
    hop_s : float, optional
        Step between windows in s.

    Returns
    -------
    t_s : np.ndarray
        End time of each window in s.
    att_db : np.ndarray
        Attenuation of the summed tone power in each window, in dB.
    """
    nwin = round(window_s * fs_hz)
    hop = round(hop_s * fs_hz)
    ends = np.arange(nwin, len(on) + 1, hop)
    # every window has the same basis (time from its own start), so the least-squares fit of
    # tone_amplitude is one pseudo-inverse applied to all windows at once
    t = np.arange(nwin) / fs_hz
    win_off = np.lib.stride_tricks.sliding_window_view(np.asarray(off, dtype=float), nwin)
    win_on = np.lib.stride_tricks.sliding_window_view(np.asarray(on, dtype=float), nwin)
    win_off, win_on = win_off[ends - nwin], win_on[ends - nwin]
    p_off = np.zeros(ends.size)
    p_on = np.zeros(ends.size)
    for f in frequencies_hz:
        w = 2 * np.pi * f
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        sincos = np.linalg.pinv(basis)[:2]
        p_off += np.sum((win_off @ sincos.T) ** 2, axis=1)
        p_on += np.sum((win_on @ sincos.T) ** 2, axis=1)
    return ends / fs_hz, 10 * np.log10(p_off / np.maximum(p_on, 1e-300))


def settling_time(t_s: np.ndarray, att_db: np.ndarray, final_db: float,
                  tolerance_db: float = 3.0, median_s: float = 2.0) -> float:
    """First time after which the attenuation stays within ``tolerance_db`` of ``final_db``.

    The track is first smoothed by a running median over ``median_s`` seconds: once a notch
    is 60-70 dB deep the residual tone is near the sensor noise and its 1-s estimate scatters
    by about +-4 dB from window to window, which is the estimator's noise, not the controller
    leaving its final attenuation. ``median_s=0`` applies the criterion to the raw track.

    Parameters
    ----------
    t_s : np.ndarray
        Times of the track in s (uniformly spaced).
    att_db : np.ndarray
        Attenuation track in dB (e.g. from :func:`attenuation_track`).
    final_db : float
        The final attenuation in dB.
    tolerance_db : float, optional
        Allowed shortfall below ``final_db`` in dB.
    median_s : float, optional
        Length of the running median in s (0: none).

    Returns
    -------
    float
        The settling time in s; the end of the track when it never settles, NaN for an empty
        track.
    """
    if att_db.size == 0:
        return float("nan")
    if median_s > 0 and t_s.size > 1:
        points = max(1, round(median_s / float(t_s[1] - t_s[0])))
        att_db = scipy.ndimage.median_filter(att_db, size=points, mode="nearest")
    ok = att_db >= final_db - tolerance_db
    bad = np.flatnonzero(~ok)
    if bad.size == 0:
        return float(t_s[0])
    last_bad = bad[-1]
    return float(t_s[last_bad + 1]) if last_bad + 1 < t_s.size else float(t_s[-1])



def adaptation_time_s(t_s: np.ndarray, att_db: np.ndarray, final_db: float,
                      tolerance_db: float = 3.0, median_s: float = 2.0) -> float:
    """Adaptation period (s): the first time the smoothed attenuation comes near ``final_db``.

    The attenuation is smoothed by a running median over ``median_s`` and must come within
    ``tolerance_db`` of ``final_db``. The way a spectrogram is read by eye ("the initial
    adaption period is around 8 seconds", thesis 8.4): when the target lines have faded to their
    controlled level. Unlike :func:`settling_time` ("stays within tolerance") it is not decided
    by a slow wander of the controlled level: on a rig whose table tone wanders the level of a
    20-30 dB notch moves by +-4-6 dB over seconds, longer than the median smooths, and "stays
    within 3 dB" then reads the wander (20-40 s whatever the step size) instead of the
    convergence.

    Parameters
    ----------
    t_s : np.ndarray
        Times of the track in s (uniformly spaced).
    att_db : np.ndarray
        Attenuation track in dB.
    final_db : float
        The final attenuation in dB.
    tolerance_db : float, optional
        Allowed shortfall below ``final_db`` in dB.
    median_s : float, optional
        Length of the running median in s (0: none).

    Returns
    -------
    float
        The adaptation time in s; the track's end when it never gets there, NaN for an empty
        track.
    """
    if att_db.size == 0:
        return float("nan")
    if median_s > 0 and t_s.size > 1:
        points = max(1, round(median_s / float(t_s[1] - t_s[0])))
        att_db = scipy.ndimage.median_filter(att_db, size=points, mode="nearest")
    reached = np.flatnonzero(att_db >= final_db - tolerance_db)
    return float(t_s[reached[0]]) if reached.size else float(t_s[-1])
