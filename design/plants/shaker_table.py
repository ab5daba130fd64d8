"""The servo-hydraulic table's actual motion for a demanded base acceleration.

The validated rig twin's table (``rig_twin.toml`` [validated], thesis Table 6.1: MAST) does not
reproduce its demand exactly. Its actual acceleration is

    a(t) = (d(t) - tau(t) d'(t)) (1 + e(t)) + h2 (d^2 - <d^2>) + h3 d^3 + f(t)

with d the demand (m/s^2), a delay tau(t) and an amplitude error e(t) that wander (first-order
Ornstein-Uhlenbeck processes of the TOML's r.m.s. and corner), quadratic and cubic distortion
(the quadratic term's mean removed by a 1 s running mean square) and a low-pass broadband floor
f(t). The delay is applied to first order (d(t - tau) = d(t) - tau d'(t)).

The table's motion does not depend on the seat (the MAST's actuators are far stiffer than the
seat's reaction forces): it is computed before the seat's simulation, as a pure function of the
demand and the run's seed, and it is what both the seat and the reference accelerometer on the
table see (:func:`actual_base`). A plant without a ``table`` entry in its description (the
ideal twin, every other plant) gets its demand back unchanged.

A multichannel plant (``rig-twin-pitch``: base in heave and pitch) keeps one such table per base
channel, ``table = {"channels": {base name: table parameters}}``; :func:`actual_base_multichannel`
moves each channel with its own parameters. The delay and amplitude wander are common to the
channels (one table, one displacement loop and oil supply: the relative phase of heave and pitch
is kept), the floor of channel j > 0 is drawn from its own generator (seed + j
``CHANNEL_SEED_STRIDE``); channel 0 moves exactly as the single-channel table does.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from seatbase.errors import InputError

TABLE_SEED_OFFSET = 6271   # the table's generator: seed + this (independent of the plant's)
MEAN_SQUARE_S = 1.0        # time constant of the running mean square (s)
CHANNEL_SEED_STRIDE = 104729   # seed step between the base channels of a multichannel table


def table_parameters(val: dict, tau_rms_s: float) -> dict:
    """The table's JSON-able parameters from ``rig_twin.toml`` [validated].

    Parameters
    ----------
    val : dict
        The [validated] table (``table_amplitude_wander_rms``, ``table_wander_corner_hz``,
        ``table_h2_per_m_s2``, ``table_h3_per_m_s2_sq``, ``table_floor_rms_m_s2``,
        ``table_floor_corner_hz``).
    tau_rms_s : float
        The calibrated delay-wander r.m.s. (s).

    Returns
    -------
    dict
        ``delay_wander_rms_s`` (s), ``amplitude_wander_rms`` (1), ``wander_corner_hz`` (Hz),
        ``h2_per_m_s2`` (1 / (m/s^2)), ``h3_per_m_s2_sq`` (1 / (m/s^2)^2), ``floor_rms_m_s2``
        (m/s^2) and ``floor_corner_hz`` (Hz), as floats.
    """
    return {"delay_wander_rms_s": float(tau_rms_s),
            "amplitude_wander_rms": float(val["table_amplitude_wander_rms"]),
            "wander_corner_hz": float(val["table_wander_corner_hz"]),
            "h2_per_m_s2": float(val["table_h2_per_m_s2"]),
            "h3_per_m_s2_sq": float(val["table_h3_per_m_s2_sq"]),
            "floor_rms_m_s2": float(val["table_floor_rms_m_s2"]),
            "floor_corner_hz": float(val["table_floor_corner_hz"])}


def _ou(rng: np.random.Generator, n: int, rho: float, rms: float) -> np.ndarray:
    """An Ornstein-Uhlenbeck (AR(1)) sequence of one-sample correlation ``rho``, r.m.s. ``rms``,
    started at rest."""
    drive = rms * math.sqrt(1.0 - rho * rho) * rng.standard_normal(n)
    return scipy.signal.lfilter([1.0], [1.0, -rho], drive)


def table_motion(table: dict, demand_m_s2: np.ndarray, fs_hz: float, seed: int,
                 floor_seed: int | None = None) -> np.ndarray:
    """The table's actual acceleration (m/s^2) for ``demand_m_s2`` (see module); seeded.

    With ``floor_seed`` the floor comes from that generator instead (the wander from ``seed``).

    Parameters
    ----------
    table : dict
        The table's parameters (:func:`table_parameters`).
    demand_m_s2 : np.ndarray
        (n,) demanded acceleration d in m/s^2.
    fs_hz : float
        Sampling rate in Hz.
    seed : int
        The run's seed (the table's generator is seed + :data:`TABLE_SEED_OFFSET`).
    floor_seed : int or None, optional
        Seed of the broadband floor's own generator; None: the wander's generator.

    Returns
    -------
    np.ndarray
        (n,) actual acceleration a in m/s^2.
    """
    d = np.asarray(demand_m_s2, dtype=float)
    n = d.size
    dt = 1.0 / fs_hz
    rng = np.random.default_rng(int(seed) + TABLE_SEED_OFFSET)
    rho = math.exp(-2.0 * math.pi * table["wander_corner_hz"] * dt)
    tau = _ou(rng, n, rho, table["delay_wander_rms_s"])
    amp = _ou(rng, n, rho, table["amplitude_wander_rms"])
    if floor_seed is not None:
        rng = np.random.default_rng(int(floor_seed) + TABLE_SEED_OFFSET)
    floor = _ou(rng, n, math.exp(-2.0 * math.pi * table["floor_corner_hz"] * dt),
                table["floor_rms_m_s2"])
    rate = np.diff(d, prepend=0.0) / dt
    k = 1.0 - math.exp(-dt / MEAN_SQUARE_S)
    sq = d * d
    mean_sq = scipy.signal.lfilter([k], [1.0, k - 1.0], sq)
    return ((d - tau * rate) * (1.0 + amp) + table["h2_per_m_s2"] * (sq - mean_sq)
            + table["h3_per_m_s2_sq"] * sq * d + floor)


def actual_base(plant, demand_m_s2: np.ndarray, seed: int) -> np.ndarray:
    """What the table really does for ``demand_m_s2`` on ``plant``.

    :func:`table_motion` when the plant has a ``table``, else the demand itself.

    Parameters
    ----------
    plant : Plant
        A single-channel plant.
    demand_m_s2 : np.ndarray
        (n,) demanded base acceleration in m/s^2.
    seed : int
        The run's seed.

    Returns
    -------
    np.ndarray
        (n,) actual base acceleration in m/s^2.

    Raises
    ------
    InputError
        If the plant's table is multichannel (use :func:`actual_base_multichannel`).
    """
    if plant.table is None:
        return np.asarray(demand_m_s2, dtype=float)
    if "channels" in plant.table:
        raise InputError(f"plant {plant.name}: a multichannel base; use "
                         "actual_base_multichannel")
    return table_motion(plant.table, demand_m_s2, plant.fs_hz, seed)


def actual_base_multichannel(plant, demand: np.ndarray, seed: int) -> np.ndarray:
    """What the table really does for a multichannel ``demand``.

    Each channel (in its unit: m/s^2, rad/s^2) through :func:`table_motion` with its own
    parameters and generator when the plant has a ``table``, else the demand itself.

    Parameters
    ----------
    plant : Plant
        A multichannel plant (its ``base_names`` and ``table["channels"]``).
    demand : np.ndarray
        (n, len(plant.base_names)) demanded base motion.
    seed : int
        The run's seed (channel j > 0 draws its floor from seed + j
        :data:`CHANNEL_SEED_STRIDE`).

    Returns
    -------
    np.ndarray
        (n, n_base) actual base motion, same units.

    Raises
    ------
    InputError
        If ``demand`` is not (n, n_base).
    """
    d = np.asarray(demand, dtype=float)
    if d.ndim != 2 or d.shape[1] != len(plant.base_names):
        raise InputError(f"plant {plant.name}: base demand must be (n, {len(plant.base_names)})"
                         f", got shape {d.shape}")
    if plant.table is None:
        return d.copy()
    channels = plant.table["channels"]
    return np.column_stack([
        table_motion(channels[name], d[:, j], plant.fs_hz, int(seed),
                     floor_seed=None if j == 0 else int(seed) + j * CHANNEL_SEED_STRIDE)
        for j, name in enumerate(plant.base_names)])
