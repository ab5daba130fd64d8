"""Random-phase multisine excitation for users to play on their shaker.

A multisine of period T (N = T fs samples) excites the DFT lines k / T inside a band with equal
amplitudes: every line (``full`` grid), only the odd lines (``odd`` grid, which leaves the
even lines free to show the level of noise and even nonlinear distortion), or every second odd
line, k = 1, 5, 9, ... (``odd-odd`` grid: the even lines show even, the odd lines k = 3, 7,
11, ... odd nonlinear distortion). Random phases, uniform in [0, 2 pi), keep the crest factor
(peak / r.m.s.) low; among ``CANDIDATES`` phase draws of the given seed the one with the lowest
crest factor is kept. Played for P whole periods the signal is exactly periodic, which
``sysid.frf`` uses for period-synchronous averaging.

``multisine_realisations`` plays M such multisines with independent phases one after another,
P periods each, for the best linear approximation (``sysid.bla``); its ``settings`` are the
design that ``sysid.timeseries.write_recording`` puts in the record's header line.
"""

from __future__ import annotations

import numpy as np

from seatbase.errors import InputError
from sysid.excitation import Excitation

GRIDS = ("full", "odd", "odd-odd")
CANDIDATES = 20


def grid_lines(period: int, period_s: float, band_hz: tuple[float, float],
               grid: str) -> np.ndarray:
    """Indices k of the excited DFT lines (frequency k / period_s Hz) of a ``period``-sample
    period: those inside ``band_hz`` (Hz, strictly between 0 and Nyquist) on the ``grid``."""
    if grid not in GRIDS:
        raise InputError(f"--grid {grid!r}: one of {', '.join(GRIDS)}")
    k = np.arange(period // 2 + 1)
    lines = (k / period_s >= band_hz[0]) & (k / period_s <= band_hz[1]) & (k > 0)
    lines &= k < period / 2
    if grid == "odd":
        lines &= k % 2 == 1
    elif grid == "odd-odd":
        lines &= k % 4 == 1
    return np.flatnonzero(lines)


def _check_design(band_hz, period_s, periods, fs_hz, rms, grid) -> tuple[int, np.ndarray]:
    """Period in samples and excited lines of a multisine request; InputError naming the
    option when it is not usable."""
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
    lines = grid_lines(n, n / fs_hz, band_hz, grid)
    if lines.size < 1:
        raise InputError(f"--band {f_low:g},{f_high:g} Hz holds no line of a {period_s:g} s"
                         f" period on the {grid} grid (line spacing 1/period)")
    return n, lines


def _one_period(lines: np.ndarray, n: int, rms: float, rng) -> tuple[np.ndarray, float]:
    """One period (n samples) of equal-amplitude random phases on ``lines``, the lowest crest
    factor of ``CANDIDATES`` draws from ``rng``, scaled to ``rms``; and its crest factor."""
    best = None
    for _ in range(CANDIDATES):
        phases = np.exp(2j * np.pi * rng.random(n // 2 + 1))
        spectrum = np.zeros(n // 2 + 1, complex)
        spectrum[lines] = phases[lines]
        x = np.fft.irfft(spectrum, n)
        crest = float(np.max(np.abs(x)) / np.sqrt(np.mean(x**2)))
        if best is None or crest < best[1]:
            best = (x, crest)
    x, crest = best
    return x * (rms / np.sqrt(np.mean(x**2))), crest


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
    grid : {"full", "odd", "odd-odd"}
        Excited lines: all in the band, the odd ones, or every second odd one (k = 1, 5, ...).
    seed : int
        Seed of the phase draws.
    channel, unit : str
        Name and unit of the channel written.

    Returns
    -------
    Excitation
        One channel; ``settings`` records the band, period, lines, grid, crest factor and seed.
    """
    n, lines = _check_design(band_hz, period_s, periods, fs_hz, rms, grid)
    x, crest = _one_period(lines, n, rms, np.random.default_rng(seed))
    settings = {"band_hz": [band_hz[0], band_hz[1]], "period_s": n / fs_hz, "periods": periods,
                "grid": grid, "lines": int(lines.size), "crest_factor": crest,
                "rms": rms, "seed": seed}
    return Excitation("multisine", fs_hz, {channel: np.tile(x, periods)}, {channel: unit},
                      float("nan"), settings)


def multisine_realisations(
    band_hz: tuple[float, float],
    period_s: float,
    periods: int,
    realisations: int,
    fs_hz: float,
    rms: float = 1.0,
    grid: str = "odd-odd",
    seed: int = 0,
    channel: str = "u",
    unit: str = "1",
) -> Excitation:
    """M random-phase multisines, one after another, each played for P whole periods.

    Parameters
    ----------
    band_hz, period_s, fs_hz, rms, grid, channel, unit
        As for ``multisine`` (Hz, s, Hz, ``unit``); the same lines and amplitudes in every
        realisation.
    periods : int
        Periods P per realisation (at least 3: the first is a transient and the noise
        variance needs two more).
    realisations : int
        Number M of independent phase realisations (at least 2).
    seed : int
        Seed of one generator whose draws give the realisations in turn (the first is
        ``multisine`` with the same seed).

    Returns
    -------
    Excitation
        One channel of M P N samples; ``settings`` is the design (``kind`` "multisine-bla",
        band, grid, period, periods, realisations, seed, r.m.s., fs, channel, lines) and the
        crest factor of each realisation.
    """
    n, lines = _check_design(band_hz, period_s, periods, fs_hz, rms, grid)
    if periods < 3:
        raise InputError(f"--periods {periods}: the best linear approximation needs at least 3"
                         " (a transient one, and two for the noise variance)")
    if not (isinstance(realisations, int) and realisations >= 2):
        raise InputError(f"--realisations must be an integer >= 2, got {realisations}")
    rng = np.random.default_rng(seed)
    drawn = [_one_period(lines, n, rms, rng) for _ in range(realisations)]
    settings = {"kind": "multisine-bla", "band_hz": [band_hz[0], band_hz[1]],
                "grid": grid, "period_s": n / fs_hz, "periods": periods,
                "realisations": realisations, "seed": seed, "rms": rms, "fs_hz": fs_hz,
                "channel": channel, "lines": int(lines.size),
                "crest_factor": [c for _, c in drawn]}
    x = np.concatenate([np.tile(period, periods) for period, _ in drawn])
    return Excitation("multisine-bla", fs_hz, {channel: x}, {channel: unit}, float("nan"),
                      settings)
