"""Road input per ISO 8608: the displacement PSD of a road class, a profile at a speed, and the
cab-floor acceleration a quarter-car vehicle model puts under the seat.

Road (ISO 8608:1995, waviness w = 2): Gd(n) = Gd(n0) (n / n0)^-2, n in cycles/m, n0 = 0.1
cycles/m, Gd in m^3 (m^2 per cycle/m), with Gd(n0) the geometric mean of the class:
A 16e-6, B 64e-6, C 256e-6, D 1024e-6, E 4096e-6, F 16384e-6, G 65536e-6, H 262144e-6 (each
class a factor 4 above the one before). The PSD is applied over the standard's band of spatial
frequencies ``BAND_CYCLES_PER_M`` = 0.011-2.83 cycles/m (wavelengths 90 m to 0.35 m), zero
outside it.

Profile (the sum of cosines with random phases): for a run of duration T at speed v the
profile is sum_k A_k cos(2 pi n_k x + phi_k) on the grid n_k = k / (v T), k = 1, 2, ..., with
A_k = sqrt(2 Gd(n_k) dn), dn = 1 / (v T), and phi_k uniform in [0, 2 pi) from the seed (numpy
``default_rng``). Sampled in time at fs (x = v t) the sum is an inverse real FFT, so it is
exact and periodic in T; its one-sided PSD over the band is Gd(n) (tested with Welch).

Vehicle (what the seat's base sees): a quarter-car, sprung mass ms on a suspension (ks, cs)
over an unsprung mass mu on a tyre kt, driven by the profile under the tyre; the cab floor is
the sprung mass (the cab taken as rigid on the chassis: no cab suspension). Transfer function
from road displacement to sprung-mass acceleration:

    a_s / z_r = s^2 kt (cs s + ks) / ((ms s^2 + cs s + ks)(mu s^2 + cs s + ks + kt)
                                      - (cs s + ks)^2)

The floor acceleration is each cosine of the profile through this transfer function (its
steady state, exact for the periodic profile). ``HEAVY_TRUCK`` holds the ASSUMED parameters:
the thesis names broadband road vibration of commercial vehicles such as heavy-duty trucks as
the future work this input serves (thesis 9.2, and the Bose Ride truck seat of 2.2), but gives
no vehicle data. The values are a quarter of a loaded two-axle truck, chosen to put the body
bounce at 1.6 Hz and the axle hop at 11.5 Hz with a suspension damping ratio of about 0.25
(heavy trucks: bounce 1.5-3 Hz, axle hop 8-15 Hz); they are not taken from a measured vehicle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fitting.errors import InputError

N0_CYCLES_PER_M = 0.1
ROAD_CLASSES = {c: 16e-6 * 4.0**i for i, c in enumerate("ABCDEFGH")}   # Gd(n0), m^3
BAND_CYCLES_PER_M = (0.011, 2.83)


@dataclass(frozen=True)
class QuarterCar:
    """Quarter-car parameters (SI): masses (kg), stiffnesses (N/m), damping (N s/m)."""

    name: str
    sprung_mass_kg: float
    unsprung_mass_kg: float
    suspension_stiffness_n_m: float
    suspension_damping_n_s_m: float
    tyre_stiffness_n_m: float

    def floor_response(self, frequency_hz) -> np.ndarray:
        """Complex a_s / z_r (m/s^2 per m of road) at ``frequency_hz``."""
        s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
        ms, mu = self.sprung_mass_kg, self.unsprung_mass_kg
        ks, cs, kt = (self.suspension_stiffness_n_m, self.suspension_damping_n_s_m,
                      self.tyre_stiffness_n_m)
        coupling = cs * s + ks
        det = (ms * s**2 + coupling) * (mu * s**2 + coupling + kt) - coupling**2
        return s**2 * kt * coupling / det


# ASSUMED (see the module docstring): body bounce 1.6 Hz, axle hop 11.5 Hz, damping ratio 0.25
HEAVY_TRUCK = QuarterCar("heavy truck (quarter, assumed)", sprung_mass_kg=4500.0,
                         unsprung_mass_kg=500.0, suspension_stiffness_n_m=6.0e5,
                         suspension_damping_n_s_m=2.6e4, tyre_stiffness_n_m=2.0e6)


def check_class(road_class) -> str:
    """The road class letter (A-H); one-line InputError otherwise."""
    if road_class not in ROAD_CLASSES:
        raise InputError(f"road.class: must be one of {', '.join(ROAD_CLASSES)}, "
                         f"got {road_class!r}")
    return road_class


def displacement_psd(road_class: str, n_cycles_per_m) -> np.ndarray:
    """Gd(n) (m^3) of ``road_class`` at spatial frequencies ``n_cycles_per_m`` (> 0)."""
    n = np.asarray(n_cycles_per_m, dtype=float)
    if not np.all(np.isfinite(n)) or np.any(n <= 0):
        raise InputError("n_cycles_per_m: spatial frequencies must be finite and > 0")
    return ROAD_CLASSES[check_class(road_class)] * (n / N0_CYCLES_PER_M) ** -2.0


def _check_run(speed_m_s: float, duration_s: float, fs_hz: float) -> int:
    for name, value in (("speed_m_s", speed_m_s), ("duration_s", duration_s),
                        ("fs_hz", fs_hz)):
        if isinstance(value, bool) or not (math.isfinite(value) and value > 0):
            raise InputError(f"road.{name}: must be finite and > 0, got {value!r}")
    n = round(duration_s * fs_hz)
    if n < 4:
        raise InputError(f"road: {duration_s:g} s at {fs_hz:g} Hz is under four samples")
    return n


def _lines(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float, seed: int):
    """(temporal frequencies f_k in Hz, complex line amplitudes A_k exp(j phi_k), samples)."""
    n = _check_run(speed_m_s, duration_s, fs_hz)
    period_s = n / fs_hz
    f = np.arange(n // 2 + 1) / period_s
    spatial = f / speed_m_s
    dn = 1.0 / (speed_m_s * period_s)
    inside = (spatial >= BAND_CYCLES_PER_M[0]) & (spatial <= BAND_CYCLES_PER_M[1])
    inside[-1] &= n % 2 == 1   # the Nyquist line of an even length has no phase: left out
    amplitude = np.zeros(f.size)
    amplitude[inside] = np.sqrt(2.0 * displacement_psd(road_class, spatial[inside]) * dn)
    phases = np.random.default_rng(int(seed)).uniform(0.0, 2.0 * np.pi, f.size)
    return f, amplitude * np.exp(1j * phases), n


def _synthesise(lines: np.ndarray, n: int) -> np.ndarray:
    """sum_k Re(lines_k exp(j 2 pi k m / n)) at m = 0..n-1, by the inverse real FFT."""
    return np.fft.irfft(lines, n) * (n / 2.0)


def profile(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float,
            seed: int = 0) -> np.ndarray:
    """Road elevation (m) under the tyre at t = k / fs for a run at ``speed_m_s`` (seeded)."""
    _, lines, n = _lines(road_class, speed_m_s, duration_s, fs_hz, seed)
    return _synthesise(lines, n)


def floor_acceleration(road_class: str, speed_m_s: float, duration_s: float, fs_hz: float,
                       seed: int = 0, vehicle: QuarterCar = HEAVY_TRUCK) -> np.ndarray:
    """Cab-floor (sprung-mass) acceleration (m/s^2) at fs of ``vehicle`` driving the road
    :func:`profile` of the same arguments (same seed, same phases)."""
    f, lines, n = _lines(road_class, speed_m_s, duration_s, fs_hz, seed)
    return _synthesise(lines * vehicle.floor_response(f), n)
