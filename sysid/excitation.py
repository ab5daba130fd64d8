"""Excitation signals of thesis section 4.2 (Table 4.2) and white identification noise.

- A: stepped sine, constant displacement amplitude over a list of frequencies.
- B: constant frequency, stepped displacement amplitude.
- C: band-limited random displacement (flat spectrum between two band edges, random phase),
  scaled to a given peak displacement.
- white: Gaussian white noise of a given r.m.s. (identification input, e.g. actuator command).

Sine steps are faded in and out with a raised-cosine taper (``FADE_S`` or 10 % of a step) so
that the table's velocity is continuous; accelerations are the exact second derivatives of the
displacement. Peak acceleration of a sine per eq. 4.1: A/1000 (2 pi f)^2 / g (in g, A in mm;
g = 9.80665 m/s^2, ``seatbase.units``).
A request whose amplitude exceeds the stroke limit or whose peak acceleration exceeds the
acceleration limit is refused (InputError naming the setting).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from seatbase.errors import InputError
from seatbase.units import GRAVITY_M_S2

FADE_S = 0.5
DEFAULT_MAX_STROKE_MM = 10.0
DEFAULT_MAX_ACCEL_G = 10.0


def default_frequencies_hz(f_min: float = 1.0, f_max: float = 20.0) -> np.ndarray:
    """Thesis frequency list: 0.25 Hz steps in 4-8 Hz (primary resonance), 1 Hz outside."""
    fine = np.arange(4.0, 8.0 + 1e-9, 0.25)
    coarse = np.arange(np.ceil(f_min), f_max + 1e-9, 1.0)
    f = np.unique(np.round(np.r_[coarse, fine], 6))
    return f[(f >= f_min) & (f <= f_max)]


def peak_acceleration_g(amplitude_mm: float, frequency_hz: float) -> float:
    """Eq. 4.1: peak acceleration (g) of a sine of displacement amplitude (mm) and frequency."""
    return amplitude_mm / 1000.0 * (2 * np.pi * frequency_hz) ** 2 / GRAVITY_M_S2


@dataclass(frozen=True)
class Excitation:
    """A generated excitation: channels (SI) at ``fs_hz``, peak acceleration, settings."""

    kind: str
    fs_hz: float
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    peak_acceleration_g: float
    settings: dict = field(default_factory=dict)


def _check_common(fs_hz: float, step_s: float) -> None:
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise InputError(f"--fs-hz must be positive, got {fs_hz}")
    if not (np.isfinite(step_s) and step_s * fs_hz >= 10):
        raise InputError(f"--duration-s {step_s} is too short at {fs_hz} Hz")


def _check_limits(
    amplitude_mm: float, frequency_hz: float, max_stroke_mm: float, max_accel_g: float
) -> float:
    if not (np.isfinite(amplitude_mm) and amplitude_mm > 0):
        raise InputError(f"--amplitude-mm must be positive, got {amplitude_mm}")
    if not (np.isfinite(frequency_hz) and frequency_hz > 0):
        raise InputError(f"--frequencies-hz must be positive, got {frequency_hz}")
    if amplitude_mm > max_stroke_mm:
        raise InputError(
            f"--amplitude-mm {amplitude_mm:g} exceeds the stroke limit"
            f" --max-stroke-mm {max_stroke_mm:g}"
        )
    peak = peak_acceleration_g(amplitude_mm, frequency_hz)
    if peak > max_accel_g:
        raise InputError(
            f"{amplitude_mm:g} mm at {frequency_hz:g} Hz needs {peak:.2f} g (eq. 4.1), over the"
            f" acceleration limit --max-accel-g {max_accel_g:g}"
        )
    return peak


def _tapered_sine(amplitude_m: float, frequency_hz: float, n: int, fs_hz: float):
    """Displacement and its exact second derivative for one faded sine step."""
    t = np.arange(n) / fs_hz
    duration = n / fs_hz
    fade = min(FADE_S, 0.1 * duration)
    w = 2 * np.pi * frequency_hz
    # taper g(t): raised cosine up over [0, fade], 1, raised cosine down over the last fade
    g = np.ones(n)
    dg = np.zeros(n)
    ddg = np.zeros(n)
    k = np.pi / fade
    up = t < fade
    down = t > duration - fade
    for mask, tau in ((up, t), (down, duration - t)):
        g[mask] = 0.5 * (1 - np.cos(k * tau[mask]))
        sign = 1.0 if mask is up else -1.0
        dg[mask] = sign * 0.5 * k * np.sin(k * tau[mask])
        ddg[mask] = 0.5 * k * k * np.cos(k * tau[mask])
    s = np.sin(w * t)
    ds = w * np.cos(w * t)
    dds = -w * w * s
    displacement = amplitude_m * g * s
    acceleration = amplitude_m * (ddg * s + 2 * dg * ds + g * dds)
    return displacement, acceleration


def _stepped(kind, steps, duration_s, fs_hz, max_stroke_mm, max_accel_g):
    _check_common(fs_hz, duration_s)
    n = round(duration_s * fs_hz)
    disp, acc, freq, amp = [], [], [], []
    peaks = []
    for amplitude_mm, frequency_hz in steps:
        peaks.append(_check_limits(amplitude_mm, frequency_hz, max_stroke_mm, max_accel_g))
        x, a = _tapered_sine(amplitude_mm / 1000.0, frequency_hz, n, fs_hz)
        disp.append(x)
        acc.append(a)
        freq.append(np.full(n, frequency_hz))
        amp.append(np.full(n, amplitude_mm))
    channels = {
        "displacement_m": np.concatenate(disp),
        "base_accel": np.concatenate(acc),
        "frequency_hz": np.concatenate(freq),
        "amplitude_mm": np.concatenate(amp),
    }
    units = {
        "displacement_m": "m",
        "base_accel": "m/s^2",
        "frequency_hz": "Hz",
        "amplitude_mm": "mm",
    }
    settings = {
        "steps": [{"amplitude_mm": a, "frequency_hz": f, "peak_acceleration_g": p}
                  for (a, f), p in zip(steps, peaks, strict=True)],
        "duration_s": duration_s,
        "max_stroke_mm": max_stroke_mm,
        "max_accel_g": max_accel_g,
    }
    return Excitation(kind, fs_hz, channels, units, float(max(peaks)), settings)


def excitation_a(
    amplitude_mm: float,
    frequencies_hz=None,
    duration_s: float = 40.0,
    fs_hz: float = 1000.0,
    max_stroke_mm: float = DEFAULT_MAX_STROKE_MM,
    max_accel_g: float = DEFAULT_MAX_ACCEL_G,
) -> Excitation:
    """Excitation A: constant displacement amplitude (mm), one step per frequency (Hz)."""
    f = default_frequencies_hz() if frequencies_hz is None else np.asarray(frequencies_hz, float)
    if f.size == 0:
        raise InputError("--frequencies-hz is empty")
    return _stepped("A", [(amplitude_mm, float(x)) for x in f], duration_s, fs_hz,
                    max_stroke_mm, max_accel_g)


def excitation_b(
    frequency_hz: float,
    amplitudes_mm,
    duration_s: float = 40.0,
    fs_hz: float = 1000.0,
    max_stroke_mm: float = DEFAULT_MAX_STROKE_MM,
    max_accel_g: float = DEFAULT_MAX_ACCEL_G,
) -> Excitation:
    """Excitation B: one frequency (Hz), one step per displacement amplitude (mm)."""
    a = np.asarray(amplitudes_mm, float).ravel()
    if a.size == 0:
        raise InputError("--amplitudes-mm is empty")
    return _stepped("B", [(float(x), frequency_hz) for x in a], duration_s, fs_hz,
                    max_stroke_mm, max_accel_g)


def excitation_c(
    peak_mm: float,
    f_low_hz: float = 0.5,
    f_high_hz: float = 20.0,
    duration_s: float = 120.0,
    fs_hz: float = 1000.0,
    seed: int = 0,
    max_stroke_mm: float = DEFAULT_MAX_STROKE_MM,
    max_accel_g: float = DEFAULT_MAX_ACCEL_G,
) -> Excitation:
    """Excitation C: band-limited random displacement with the given peak (mm).

    Flat amplitude spectrum on [f_low_hz, f_high_hz] with random phases (periodic over the
    record), so displacement and acceleration are exact. The peak acceleration is the actual
    one of the signal; eq. 4.1 at f_high_hz is reported as ``eq41_bound_g``.
    """
    _check_common(fs_hz, duration_s)
    if not (0 <= f_low_hz < f_high_hz < fs_hz / 2):
        raise InputError(f"band {f_low_hz:g}-{f_high_hz:g} Hz must be inside 0-{fs_hz / 2:g} Hz")
    if not (np.isfinite(peak_mm) and peak_mm > 0):
        raise InputError(f"--amplitude-mm must be positive, got {peak_mm}")
    if peak_mm > max_stroke_mm:
        raise InputError(
            f"--amplitude-mm {peak_mm:g} exceeds the stroke limit"
            f" --max-stroke-mm {max_stroke_mm:g}"
        )
    n = round(duration_s * fs_hz)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    band = (f >= max(f_low_hz, f[1])) & (f <= f_high_hz)
    rng = np.random.default_rng(seed)
    spectrum = np.where(band, np.exp(2j * np.pi * rng.random(f.size)), 0)
    x = np.fft.irfft(spectrum, n)
    a = np.fft.irfft(-((2 * np.pi * f) ** 2) * spectrum, n)
    scale = peak_mm / 1000.0 / np.max(np.abs(x))
    x *= scale
    a *= scale
    peak = float(np.max(np.abs(a)) / GRAVITY_M_S2)
    if peak > max_accel_g:
        raise InputError(
            f"random {peak_mm:g} mm peak up to {f_high_hz:g} Hz reaches {peak:.2f} g, over the"
            f" acceleration limit --max-accel-g {max_accel_g:g}"
        )
    settings = {"peak_mm": peak_mm, "f_low_hz": f_low_hz, "f_high_hz": f_high_hz,
                "duration_s": duration_s, "seed": seed,
                "eq41_bound_g": peak_acceleration_g(peak_mm, f_high_hz),
                "max_stroke_mm": max_stroke_mm, "max_accel_g": max_accel_g}
    return Excitation("C", fs_hz, {"displacement_m": x, "base_accel": a},
                      {"displacement_m": "m", "base_accel": "m/s^2"}, peak, settings)


def white_noise(
    rms: float = 1.0, duration_s: float = 60.0, fs_hz: float = 1000.0, seed: int = 0,
    channel: str = "u",
) -> Excitation:
    """Gaussian white identification noise of the given r.m.s. (channel ``u`` by default)."""
    _check_common(fs_hz, duration_s)
    if not (np.isfinite(rms) and rms > 0):
        raise InputError(f"--rms must be positive, got {rms}")
    n = round(duration_s * fs_hz)
    u = np.random.default_rng(seed).normal(0.0, rms, n)
    settings = {"rms": rms, "duration_s": duration_s, "seed": seed}
    return Excitation("white", fs_hz, {channel: u}, {channel: "1"}, float("nan"), settings)
