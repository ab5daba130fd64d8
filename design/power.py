"""Electrical power of the seat's drives: what the actuators' forces cost at the supply.

Per actuator k (a tubular linear motor on its servo drive), from its force F_k (N) and its
stroke velocity v_k (m/s, the forcer relative to the rod, positive in the direction of
positive force):

    i_k      = |F_k| / K_f                          current (A r.m.s., K_f in N per A r.m.s.)
    P_cu,k   = R i_k^2                              copper loss of the winding
    P_mech,k = F_k v_k                              mechanical power delivered to the stroke
    P_mot,k  = P_mech,k + P_cu,k                    power into the motor's terminals
    P_drv,k  = P_q + V_d i_k                        drive loss: quiescent (logic, control card)
                                                    plus the power bridge's conduction and
                                                    switching loss, proportional to |i|
    P_el,k   = max(P_mot,k, 0) + P_drv,k            without regeneration (the default)
    P_el,k   = P_mot,k + P_drv,k                    with regeneration

and the electrical power is the sum over the actuators. Without regeneration the power a
motor returns (P_mot < 0, the load driving the actuator harder than its copper loss) is burnt
in the drive's shunt regulator and counts as nothing: the supply never gets it back, and the
drives do not share a DC bus. K_f, R, P_q and V_d are :class:`DrivePower`, read from the
plant's data file (``[power]`` of ``design/plants/rig_twin.toml``, each value with its
source). The functions take (n,) arrays for one actuator or (n, channels) arrays, one column
per actuator, so that they serve single- and multichannel plants alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from seatbase.errors import InputError

POWER_KEYS = ("force_constant_n_per_a", "winding_resistance_ohm", "drive_quiescent_w",
              "drive_loss_v", "regeneration")


@dataclass(frozen=True)
class DrivePower:
    """Parameters of one actuator and its drive (all actuators alike).

    Attributes
    ----------
    force_constant_n_per_a : K_f, force per current (N per A r.m.s.).
    winding_resistance_ohm : R, phase-equivalent winding resistance (ohm): copper loss R i^2.
    drive_quiescent_w : P_q, the drive's loss at zero current (W).
    drive_loss_v : V_d, the drive's loss per ampere of |i| (W/A = V).
    regeneration : whether power returned by the motor reaches the supply (False: burnt).
    """

    force_constant_n_per_a: float
    winding_resistance_ohm: float
    drive_quiescent_w: float
    drive_loss_v: float
    regeneration: bool = False

    def __post_init__(self):
        if not (np.isfinite(self.force_constant_n_per_a) and self.force_constant_n_per_a > 0):
            raise InputError(f"power: force_constant_n_per_a must be > 0, got "
                             f"{self.force_constant_n_per_a!r}")
        for name in ("winding_resistance_ohm", "drive_quiescent_w", "drive_loss_v"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InputError(f"power: {name} must be finite and >= 0, got {value!r}")
        if not isinstance(self.regeneration, bool):
            raise InputError(f"power: regeneration must be true or false, got "
                             f"{self.regeneration!r}")

    def as_dict(self) -> dict:
        """The parameters as a plain dict (for records).

        Returns
        -------
        dict
            :data:`POWER_KEYS` -> value.
        """
        return {key: getattr(self, key) for key in POWER_KEYS}


def drive_power(table: dict, where: str = "[power]") -> DrivePower:
    """A :class:`DrivePower` from a TOML table with exactly :data:`POWER_KEYS`.

    Parameters
    ----------
    table : dict
        The ``[power]`` table: ``force_constant_n_per_a`` (N/A r.m.s.),
        ``winding_resistance_ohm`` (ohm), ``drive_quiescent_w`` (W), ``drive_loss_v`` (V) and
        ``regeneration`` (bool).
    where : str, optional
        The table's name for the error messages.

    Returns
    -------
    DrivePower
        The validated parameters.

    Raises
    ------
    InputError
        If ``table`` is not a table, misses or adds a key, has a value that is not a number,
        or a value out of range (K_f <= 0, a negative loss, a non-boolean regeneration).
    """
    if not isinstance(table, dict):
        raise InputError(f"{where}: must be a table")
    missing = [k for k in POWER_KEYS if k not in table]
    unknown = [k for k in table if k not in POWER_KEYS]
    if missing or unknown:
        raise InputError(f"{where}: missing {', '.join(missing) or 'nothing'}, "
                         f"unknown {', '.join(unknown) or 'nothing'}")
    numbers = []
    for key in POWER_KEYS[:-1]:
        value = table[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InputError(f"{where}.{key}: must be a number, got {value!r}")
        numbers.append(float(value))
    return DrivePower(*numbers, regeneration=table["regeneration"])


def _channels(force_n, velocity_m_s) -> tuple[np.ndarray, np.ndarray]:
    """(n, channels) float arrays of force and velocity; InputError on shape or NaN."""
    force = np.asarray(force_n, dtype=float)
    velocity = np.asarray(velocity_m_s, dtype=float)
    if force.shape != velocity.shape or force.ndim not in (1, 2):
        raise InputError(f"power: force {force.shape} and velocity {velocity.shape} must be "
                         "equal (n,) or (n, channels) arrays")
    if not (np.all(np.isfinite(force)) and np.all(np.isfinite(velocity))):
        raise InputError("power: force and velocity must be finite")
    if force.ndim == 1:
        return force[:, None], velocity[:, None]
    return force, velocity


def current_a(force_n, params: DrivePower) -> np.ndarray:
    """Each actuator's current |F| / K_f (A r.m.s.), the shape of ``force_n``.

    Parameters
    ----------
    force_n : array_like
        Actuator force in N, any shape.
    params : DrivePower
        The drive's parameters.

    Returns
    -------
    np.ndarray
        Current in A r.m.s.
    """
    return np.abs(np.asarray(force_n, dtype=float)) / params.force_constant_n_per_a


def electrical_power_w(force_n, velocity_m_s, params: DrivePower) -> np.ndarray:
    """Electrical power at the supply (W), summed over the actuators: (n,).

    P_el = max(P_mech + P_cu, 0) + P_q + V_d |i| per actuator without regeneration, no max
    with it (module docstring).

    Parameters
    ----------
    force_n : array_like
        (n,) or (n, channels) force of each actuator (N).
    velocity_m_s : array_like
        The same shape: each actuator's stroke velocity (m/s).
    params : DrivePower
        The drive's parameters.

    Returns
    -------
    np.ndarray
        (n,) electrical power in W.

    Raises
    ------
    InputError
        If the shapes differ or are not (n,) or (n, channels), or a value is not finite.
    """
    force, velocity = _channels(force_n, velocity_m_s)
    i = current_a(force, params)
    motor = force * velocity + params.winding_resistance_ohm * i * i
    if not params.regeneration:
        motor = np.maximum(motor, 0.0)
    return np.sum(motor + params.drive_quiescent_w + params.drive_loss_v * i, axis=1)


def idle_power_w(channels: int, params: DrivePower) -> float:
    """The electrical power of ``channels`` drives at zero force (W): their quiescent loss.

    Parameters
    ----------
    channels : int
        Number of actuators (drives).
    params : DrivePower
        The drive's parameters.

    Returns
    -------
    float
        The quiescent power channels P_q in W.
    """
    return float(channels) * params.drive_quiescent_w


def actuator_probe(actuator_states) -> np.ndarray:
    """The state indices the closed loop stores for ``Plant.actuator_states``.

    Force and velocity index of each actuator in turn, [f_0, v_0, f_1, v_1, ...].

    Parameters
    ----------
    actuator_states : sequence of (int, int, float)
        ``Plant.actuator_states``: per actuator the state index of its force, of its stroke
        velocity, and its share of that force.

    Returns
    -------
    np.ndarray
        (2 channels,) int64 state indices.
    """
    return np.array([i for force, velocity, _ in actuator_states for i in (force, velocity)],
                    dtype=np.int64)


def actuator_signals(actuator_states, probed) -> tuple[np.ndarray, np.ndarray]:
    """Force and stroke velocity of each actuator from the closed loop's probed states.

    Parameters
    ----------
    actuator_states : sequence of (int, int, float)
        ``Plant.actuator_states``: per actuator the state index of its force, of its stroke
        velocity, and its share of that force.
    probed : array_like
        (n, 2 channels) columns of the states named by :func:`actuator_probe`.

    Returns
    -------
    force : np.ndarray
        (n, channels) force in N (the probed force times the actuator's share).
    velocity : np.ndarray
        (n, channels) stroke velocity in m/s.
    """
    probed = np.asarray(probed, dtype=float)
    share = np.array([s for _, _, s in actuator_states], dtype=float)
    return probed[:, 0::2] * share, probed[:, 1::2]


def power_summary(power_w: np.ndarray, fs_hz: float, window: np.ndarray,
                  run: slice) -> dict:
    """Mean and peak power over the samples ``window`` (index array) and energy over ``run``.

    Parameters
    ----------
    power_w : np.ndarray
        (n,) electrical power in W.
    fs_hz : float
        Sampling rate in Hz.
    window : np.ndarray
        Indices of the samples of the assessment window.
    run : slice
        The samples of the run.

    Returns
    -------
    dict
        ``electrical_power_mean_w`` and ``electrical_power_peak_w`` (W; None for an empty
        window) and ``electrical_energy_j`` (J: the sum of power / fs over the run's samples).
    """
    p = np.asarray(power_w, dtype=float)
    in_window = p[window]
    in_run = p[run]
    return {
        "electrical_power_mean_w": float(np.mean(in_window)) if in_window.size else None,
        "electrical_power_peak_w": float(np.max(in_window)) if in_window.size else None,
        "electrical_energy_j": float(np.sum(in_run) / fs_hz),
    }
