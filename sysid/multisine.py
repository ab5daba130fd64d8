"""Random-phase multisine excitation for users to play on their shaker.

A multisine of period T (N = T fs samples) excites the DFT lines k / T inside a band with equal
amplitudes: every line (``full`` grid) or only the odd lines (``odd`` grid, which leaves the
even lines free to show the level of noise and nonlinear distortion). Random phases, uniform
in [0, 2 pi), keep the crest factor (peak / r.m.s.) low; among ``CANDIDATES`` phase draws of
the given seed the one with the lowest crest factor is kept. Played for P whole periods the
signal is exactly periodic, which ``sysid.frf`` uses for period-synchronous averaging.
"""

from __future__ import annotations

import numpy as np

from seatbase.errors import InputError
from sysid.excitation import Excitation

GRIDS = ("full", "odd")
CANDIDATES = 20


def multisine(
    band_hz: tuple[float, float],
    period_s: float,
    periods: int,
    fs_hz: float,
    rms: float = 1.0,
    grid: str = "full",
    seed: int = 0,
    channel: str = "u",
    unit: str = "1",
) -> Excitation:
    """Random-phase multisine of ``periods`` whole periods.

    Parameters
    ----------
    band_hz : (float, float)
        Lowest and highest excited frequency, Hz (inside 0 to fs_hz / 2).
    period_s : float
        Period T, s; T fs must be a whole number of samples. Line spacing 1 / T Hz.
    periods : int
        Number of periods P (at least 2: the first is a transient for the structure).
    fs_hz : float
        Sampling rate, Hz.
    rms : float
        R.m.s. of the signal, in ``unit``.
    grid : {"full", "odd"}
        Excited lines: all in the band, or the odd ones only.
    seed : int
        Seed of the phase draws.
    channel, unit : str
        Name and unit of the channel written.

    Returns
    -------
    Excitation
        One channel; ``settings`` records the band, period, lines, grid, crest factor and seed.
    """
    if grid not in GRIDS:
        raise InputError(f"--grid {grid!r}: one of {', '.join(GRIDS)}")
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise InputError(f"--fs-hz must be positive, got {fs_hz}")
    n = period_s * fs_hz
    if not (np.isfinite(n) and n >= 16 and abs(n - round(n)) < 1e-6 * n):
        raise InputError(f"--period-s {period_s:g} must be a whole number (>= 16) of samples"
                         f" at {fs_hz:g} Hz")
    n = round(n)
    if not (isinstance(periods, int) and periods >= 2):
        raise InputError(f"--periods must be an integer >= 2, got {periods}")
    f_low, f_high = band_hz
    if not 0 < f_low < f_high < fs_hz / 2:
        raise InputError(f"--band {f_low:g},{f_high:g} Hz must lie inside 0-{fs_hz / 2:g} Hz")
    if not (np.isfinite(rms) and rms > 0):
        raise InputError(f"--rms must be positive, got {rms}")
    k = np.arange(n // 2 + 1)
    lines = (k / period_s >= f_low) & (k / period_s <= f_high) & (k > 0) & (k < n / 2)
    if grid == "odd":
        lines &= k % 2 == 1
    if np.count_nonzero(lines) < 1:
        raise InputError(f"--band {f_low:g},{f_high:g} Hz holds no line of a {period_s:g} s"
                         " period (line spacing 1/period)")
    rng = np.random.default_rng(seed)
    best = None
    for _ in range(CANDIDATES):
        spectrum = np.where(lines, np.exp(2j * np.pi * rng.random(k.size)), 0)
        x = np.fft.irfft(spectrum, n)
        crest = float(np.max(np.abs(x)) / np.sqrt(np.mean(x**2)))
        if best is None or crest < best[1]:
            best = (x, crest)
    x, crest = best
    x *= rms / np.sqrt(np.mean(x**2))
    settings = {"band_hz": [f_low, f_high], "period_s": n / fs_hz, "periods": periods,
                "grid": grid, "lines": int(np.count_nonzero(lines)), "crest_factor": crest,
                "rms": rms, "seed": seed}
    return Excitation("multisine", fs_hz, {channel: np.tile(x, periods)}, {channel: unit},
                      float("nan"), settings)
