"""The chapter 5 calibration report of ``rig-twin``: stepped-sine transmissibility of the empty
seat (per base level) and of the seat with the test dummy, against the thesis's observations."""

from __future__ import annotations

import math

import numpy as np

from design.plants.base import Plant
from design.plants.rig_twin import rig_twin
from design.plants.rig_twin_setup import RIG_TWIN_TOML, load_rig_parameters
from design.plants.simulation import simulate
from seatbase.units import GRAVITY_M_S2


def stepped_sine_transmissibility(plant: Plant, frequencies_hz, amplitude_m_s2: float,
                                  sensor: str = "seat_pan", cycles_s: float = 3.0,
                                  force: bool = False) -> np.ndarray:
    """Stepped-sine |output / base| (or |output / force| with ``force``) per frequency.

    Each frequency is a fresh run of ``cycles_s`` seconds; the second half is fitted.

    Parameters
    ----------
    plant : Plant
        The plant to excite.
    frequencies_hz : sequence of float
        The sine frequencies in Hz.
    amplitude_m_s2 : float
        Sine amplitude: base acceleration in m/s^2, or with ``force`` the command in the
        plant's command unit.
    sensor : str, optional
        The output sensor.
    cycles_s : float, optional
        Length of each run in s.
    force : bool, optional
        Drive the command instead of the base.

    Returns
    -------
    np.ndarray
        The amplitude ratio per frequency (sensor unit per input unit).
    """
    idx = plant.sensor_index(sensor)
    n = int(cycles_s * plant.fs_hz)
    t = np.arange(n) / plant.fs_hz
    half = slice(n // 2, n)
    out = []
    for f in frequencies_hz:
        drive = amplitude_m_s2 * np.sin(2 * np.pi * f * t)
        base, cmd = (np.zeros(n), drive) if force else (drive, np.zeros(n))
        y = simulate(plant, base, cmd)[:, idx]
        basis = np.column_stack([np.sin(2 * np.pi * f * t[half]), np.cos(2 * np.pi * f * t[half])])
        coef = np.linalg.lstsq(basis, y[half], rcond=None)[0]
        out.append(math.hypot(coef[0], coef[1]) / amplitude_m_s2)
    return np.asarray(out)


CALIBRATION_LEVELS_G = (0.05, 0.1, 0.2, 0.5, 1.0)


def calibration_report(config: dict | None = None) -> dict:
    """Chapter 5 checks of rig-twin: empty-seat transmissibility and the seat with the dummy.

    Stepped sine 1-25 Hz in 0.5 Hz steps (as thesis 5.2.2/5.2.4), no measurement noise. The
    empty seat is reported at each base level of ``CALIBRATION_LEVELS_G`` (the thesis used
    0.05-5 g; the friction of the damper makes the resonance level-dependent); the checks use
    0.1 g. With the dummy: the seat-pan response to the actuator force (111.6 N per actuator,
    thesis 5.2.4) and the base-to-seat-pan transmissibility at 0.1 g.

    Parameters
    ----------
    config : dict or None, optional
        Rig parameters as read from ``rig_twin.toml``; None: the shipped file.

    Returns
    -------
    dict
        ``empty_seat`` (per level: ``base_g``, ``resonance_hz``, ``peak_transmissibility``),
        the 0.1 g values, ``empty_ok`` (resonance 10-14 Hz, peak over 2), the dummy's first
        resonances (Hz) and peak, ``dummy_ok`` (first resonance below 10 Hz), the thesis's
        statements and the parameter file's name.
    """
    cfg = config or load_rig_parameters()
    freqs = np.arange(1.0, 25.01, 0.5)
    empty = rig_twin(occupant=None, measurement_noise=False, config=cfg)
    levels = []
    for level in CALIBRATION_LEVELS_G:
        tr = stepped_sine_transmissibility(empty, freqs, level * GRAVITY_M_S2)
        i = int(np.argmax(tr))
        levels.append({"base_g": level, "resonance_hz": float(freqs[i]),
                       "peak_transmissibility": float(tr[i])})
    check = next(lv for lv in levels if lv["base_g"] == 0.1)
    dummy = rig_twin(occupant="dummy", measurement_noise=False, config=cfg)
    force = stepped_sine_transmissibility(dummy, freqs, 2 * 111.6, force=True)
    trans = stepped_sine_transmissibility(dummy, freqs, 0.1 * GRAVITY_M_S2)
    first_force = _first_peak(freqs, force)
    first_trans = _first_peak(freqs, trans)
    return {
        "empty_seat": levels,
        "empty_resonance_hz": check["resonance_hz"],
        "empty_peak_transmissibility": check["peak_transmissibility"],
        "empty_ok": bool(10.0 <= check["resonance_hz"] <= 14.0
                         and check["peak_transmissibility"] > 2.0),
        "dummy_first_resonance_force_hz": first_force,
        "dummy_first_resonance_transmissibility_hz": first_trans,
        "dummy_peak_transmissibility": float(np.max(trans)),
        "dummy_ok": bool(first_trans < 10.0),
        "thesis": {"empty": "resonance between 10 and 14 Hz, peak transmissibility over 2 "
                            "(5.2.2)", "dummy": "first resonance below 10 Hz (5.2.4)"},
        "parameters": str(RIG_TWIN_TOML.name),
    }


def _first_peak(freqs: np.ndarray, values: np.ndarray) -> float:
    """Frequency of the first local maximum (or the global maximum if none is interior)."""
    for i in range(1, values.size - 1):
        if values[i] > values[i - 1] and values[i] >= values[i + 1]:
            return float(freqs[i])
    return float(freqs[int(np.argmax(values))])
