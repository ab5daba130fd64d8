"""The ``rig-twin`` kernel's parameter vector: scalar slots, filter, linear system, sampling.

The continuous linear part (A, B) of the seat and occupant, its zero-order-hold sampling per
mass factor, and the ``RP_*`` slots taken from ``rig_twin.toml`` (layout in
:mod:`design.plants.rig_twin_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.signal

from design.plants.base import Occupant
from design.plants.rig_twin_kernel import (
    N_INPUTS,
    RP_AAF,
    RP_ARRAYS,
    RP_CSTOP,
    RP_CV,
    RP_DELTA,
    RP_DRIFT,
    RP_DT,
    RP_FC,
    RP_FCONT,
    RP_FPEAK,
    RP_GAIN,
    RP_HEAD,
    RP_KSTOP,
    RP_MC_RAMP,
    RP_MC_START,
    RP_MS,
    RP_N,
    RP_NOISE,
    RP_NSUB,
    RP_PELVIS,
    RP_Q,
    RP_SCALE0,
    RP_SCALE1,
    RP_SHOULDER,
    RP_TAUACT,
    RP_TAUTH,
    RP_TRAVEL,
)
from design.plants.rig_twin_setup import _body_index
from seatbase.errors import InputError


def rig_linear_system(occupant_mass, damping, stiffness, seat_damping, seat_stiffness,
                      seat_mass_kg: float, spring_n_per_m: float, viscous_n_s_per_m: float,
                      actuator_tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Continuous linear part (A, B) of rig-twin in x = [r_s, v_s, r (n), v (n), F].

    Inputs u = [base acceleration, force demand, non-linear force on the pan]. Seat row:
    (-k r_s - c_v v_s + F + u3 + sum(c_i (v_i - v_s) + k_i (r_i - r_s))) / m_s - a_base; body
    rows: M^-1 (c_seat v_s + k_seat r_s - C v - K r) - a_base (relative coordinates, a
    free-floating occupant); F' = (demand - F) / tau.

    Parameters
    ----------
    occupant_mass, damping, stiffness : np.ndarray
        (n, n) occupant mass (kg; all zero for the empty seat), damping (N s/m), stiffness (N/m).
    seat_damping, seat_stiffness : np.ndarray
        (n,) each body's coupling to the seat pan (N s/m, N/m).
    seat_mass_kg, spring_n_per_m, viscous_n_s_per_m : float
        Seat mass m_s (kg), suspension spring k (N/m) and viscous damping c_v (N s/m) at the pan.
    actuator_tau_s : float
        Time constant tau of the actuator force (s).

    Returns
    -------
    a : np.ndarray
        (3 + 2n, 3 + 2n) matrix A of x' = A x + B u.
    b : np.ndarray
        (3 + 2n, 3) matrix B.
    """
    n = occupant_mass.shape[0]
    m = 3 + 2 * n
    a = np.zeros((m, m))
    b = np.zeros((m, N_INPUTS))
    a[0, 1] = 1.0
    a[1, 0] = -(spring_n_per_m + seat_stiffness.sum()) / seat_mass_kg
    a[1, 1] = -(viscous_n_s_per_m + seat_damping.sum()) / seat_mass_kg
    a[1, 2:2 + n] = seat_stiffness / seat_mass_kg
    a[1, 2 + n:2 + 2 * n] = seat_damping / seat_mass_kg
    a[1, m - 1] = 1.0 / seat_mass_kg
    a[2:2 + n, 2 + n:2 + 2 * n] = np.eye(n)
    minv = np.linalg.inv(occupant_mass) if np.any(occupant_mass) else np.zeros((n, n))
    a[2 + n:2 + 2 * n, 0] = minv @ seat_stiffness
    a[2 + n:2 + 2 * n, 1] = minv @ seat_damping
    a[2 + n:2 + 2 * n, 2:2 + n] = -minv @ stiffness
    a[2 + n:2 + 2 * n, 2 + n:2 + 2 * n] = -minv @ damping
    a[m - 1, m - 1] = -1.0 / actuator_tau_s
    b[1, 0] = -1.0
    b[2 + n:2 + 2 * n, 0] = -1.0 if np.any(occupant_mass) else 0.0
    b[m - 1, 1] = 1.0 / actuator_tau_s
    b[1, 2] = 1.0 / seat_mass_kg
    return a, b


def _mass_scaled(a: np.ndarray, n: int, scale: float) -> np.ndarray:
    out = a.copy()
    out[2 + n:2 + 2 * n, :] /= scale
    return out


def _scalar_parameters(cfg: dict, occ: Occupant, schedule, damper_drift_per_s: float,
                       measurement_noise: bool, fs_hz: float) -> dict[int, float]:
    """The ``RP_*`` slots before the arrays, from the TOML file (values at the seat pan)."""
    sus, act, meas = cfg["suspension"], cfg["actuator"], cfg["measurement"]
    ratio = float(sus["lever_ratio"])
    scale0, scale1, start, ramp = schedule
    return {
        RP_DT: 1.0 / fs_hz,
        RP_NSUB: float(int(cfg["integration_substeps"])),
        RP_MS: float(sus["seat_mass_kg"]),
        RP_CV: float(sus["damper_viscous_n_s_per_m"]) / ratio**2,
        RP_FC: float(sus["damper_friction_n"]) / ratio,
        RP_DELTA: float(sus["damper_presliding_m"]) * ratio,
        RP_KSTOP: float(sus["end_stop_stiffness_n_per_m"]),
        RP_CSTOP: float(sus["end_stop_damping_n_s_per_m"]),
        RP_TRAVEL: float(sus["end_stop_travel_m"]),
        RP_FPEAK: float(act["count"]) * float(act["peak_force_n"]),
        RP_FCONT: float(act["count"]) * float(act["continuous_force_n"]),
        RP_TAUTH: float(act["thermal_time_constant_s"]),
        RP_TAUACT: 1.0 / (2 * math.pi * float(act["bandwidth_hz"])),
        RP_NOISE: float(meas["noise_rms_m_s2"]) if measurement_noise else 0.0,
        RP_Q: float(meas["quantisation_m_s2"]) if measurement_noise else 0.0,
        RP_N: float(occ.system.mass_kg.shape[0]),
        RP_MC_START: start,
        RP_MC_RAMP: ramp,
        RP_SCALE0: scale0,
        RP_SCALE1: scale1,
        RP_DRIFT: float(damper_drift_per_s),
        RP_PELVIS: float(_body_index(occ, "lower_torso")),
        RP_SHOULDER: float(_body_index(occ, "upper_torso")),
        RP_HEAD: float(occ.system.head_index),
    }


def head_vector(cfg: dict, head: dict[int, float], size: int, fs_hz: float) -> np.ndarray:
    """The first ``size`` parameter slots: the ``head`` slots and the anti-aliasing filter.

    Unit drive gain unless ``head`` gives one; the filter's coefficients at ``RP_AAF``.

    Parameters
    ----------
    cfg : dict
        The parsed ``rig_twin.toml``.
    head : dict of int to float
        ``RP_*`` slot -> value.
    size : int
        Number of slots (``RP_ARRAYS``).
    fs_hz : float
        Sampling rate in Hz (of the 2nd-order Butterworth anti-aliasing filter).

    Returns
    -------
    np.ndarray
        (size,) parameter slots.
    """
    params = np.zeros(size)
    params[RP_GAIN] = 1.0
    for key, value in head.items():
        params[key] = value
    b, a = scipy.signal.butter(2, float(cfg["measurement"]["antialias_cutoff_hz"]), fs=fs_hz)
    params[RP_AAF:RP_AAF + 5] = [b[0], b[1], b[2], a[1], a[2]]
    return params


def _parameter_vector(cfg: dict, occ: Occupant, empty: bool, head: dict[int, float],
                      fs_hz: float) -> np.ndarray:
    """Scalars, anti-aliasing filter, continuous (A, B) and the sampled [Ad | Bd] per mass
    factor (layout in :mod:`design.plants.rig_twin_kernel`)."""
    body = occ.system
    n = body.mass_kg.shape[0]
    sus = cfg["suspension"]
    params = head_vector(cfg, head, RP_ARRAYS, fs_hz)
    a_c, b_c = rig_linear_system(
        np.zeros((n, n)) if empty else body.mass_kg, body.damping_n_s_per_m,
        body.stiffness_n_per_m, body.seat_damping_n_s_per_m, body.seat_stiffness_n_per_m,
        float(sus["seat_mass_kg"]), float(sus["spring_n_per_m"]) / float(sus["lever_ratio"])**2,
        head[RP_CV], head[RP_TAUACT],
    )
    sampled = []
    for s in (head[RP_SCALE0], head[RP_SCALE1]):
        ad, bd, *_ = scipy.signal.cont2discrete(
            (_mass_scaled(a_c, n, s), b_c, np.eye(a_c.shape[0]), np.zeros(b_c.shape)),
            head[RP_DT] / head[RP_NSUB], method="zoh")
        sampled.append(np.hstack([ad, bd]).ravel())
    params = np.concatenate([params, a_c.ravel(), b_c.ravel(), *sampled])
    if not np.all(np.isfinite(params)):
        raise InputError("rig-twin: non-finite parameter (check rig_twin.toml and the fit)")
    return params
