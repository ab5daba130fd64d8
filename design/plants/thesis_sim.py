"""The ``thesis-sim`` plant of thesis 7.6 and 7.8: error = P base + S u.

P(s) = 75^2 / (s^2 + 2 0.35 75 s + 75^2) and S(s) = 1.2 157^2 / (s^2 + 2 0.2 157 s + 157^2)
(rad/s), each sampled at 1 kHz through a zero-order hold (``scipy.signal.cont2discrete``).
Sensors: [error]; the command is dimensionless ("1").
"""

from __future__ import annotations

import numpy as np
import scipy.signal

from design.plants.base import Plant, PlantKind, register_plant
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel

CODE = 1
FS_HZ = 1000.0
COMMAND_LIMIT = 100.0          # a bound far above what the tones need (dimensionless command)
# pstate: [0:2] P state, [2:4] S state. pparams: A_P (4, row-major), B_P (2), C_P (2),
# A_S (4), B_S (2), C_S (2).
N_STATE = 4


@cached_kernel()
def thesis_sim_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance thesis-sim one sample; ``outputs_out[0]`` = error at the next sample.

    Parameters
    ----------
    pstate : np.ndarray
        Flat float64 plant state (mutated in place).
    pparams : np.ndarray
        Flat float64 plant constants.
    base_accel_m_s2 : float
        Base acceleration of sample n (m/s^2), held over [n, n+1).
    command : float
        Command of sample n (the plant's command unit), held over [n, n+1).
    outputs_out : np.ndarray
        Receives the sensor values sampled at n+1.
    """
    p0 = pstate[0]
    p1 = pstate[1]
    s0 = pstate[2]
    s1 = pstate[3]
    pstate[0] = pparams[0] * p0 + pparams[1] * p1 + pparams[4] * base_accel_m_s2
    pstate[1] = pparams[2] * p0 + pparams[3] * p1 + pparams[5] * base_accel_m_s2
    pstate[2] = pparams[8] * s0 + pparams[9] * s1 + pparams[12] * command
    pstate[3] = pparams[10] * s0 + pparams[11] * s1 + pparams[13] * command
    outputs_out[0] = (
        pparams[6] * pstate[0]
        + pparams[7] * pstate[1]
        + pparams[14] * pstate[2]
        + pparams[15] * pstate[3]
    )


def thesis_sim_transfer_functions() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Return the continuous P(s) and S(s) of thesis 7.6/7.8 as (num, den) in rad/s.

    Returns
    -------
    dict of str to (np.ndarray, np.ndarray)
        ``primary`` P(s) (base acceleration to error) and ``secondary`` S(s) (command to
        error), numerator and denominator in decreasing powers of s.
    """
    wp, zp = 75.0, 0.35
    ws, zs = 157.0, 0.2
    return {
        "primary": (np.array([wp**2]), np.array([1.0, 2 * zp * wp, wp**2])),
        "secondary": (np.array([1.2 * ws**2]), np.array([1.0, 2 * zs * ws, ws**2])),
    }


def _zoh_2x2(num: np.ndarray, den: np.ndarray, fs_hz: float) -> np.ndarray:
    a, b, c, d = scipy.signal.tf2ss(num, den)
    ad, bd, cd, dd, _ = scipy.signal.cont2discrete((a, b, c, d), 1.0 / fs_hz, method="zoh")
    if abs(float(dd.ravel()[0])) > 0.0:
        raise ValueError("thesis-sim paths must be strictly proper")
    return np.concatenate([ad.ravel(), bd.ravel(), cd.ravel()])


def thesis_sim(**options) -> Plant:
    """The thesis-sim plant (error = P base + S u), ZOH-sampled at 1 kHz; takes no options.

    Parameters
    ----------
    **options : dict
        Must be empty (the builder interface of every plant).

    Returns
    -------
    Plant
        The plant: sensor ``error``, dimensionless command limited to :data:`COMMAND_LIMIT`.

    Raises
    ------
    InputError
        If any option is given.
    """
    if options:
        raise InputError(f"thesis-sim takes no options (got {', '.join(options)})")
    tfs = thesis_sim_transfer_functions()
    params = np.concatenate(
        [_zoh_2x2(*tfs["primary"], FS_HZ), _zoh_2x2(*tfs["secondary"], FS_HZ), np.zeros(8)]
    )
    return Plant(
        name="thesis-sim",
        code=CODE,
        fs_hz=FS_HZ,
        sensor_names=("error",),
        command_unit="1",
        command_limit=COMMAND_LIMIT,
        kernel=thesis_sim_kernel,
        params=params,
        initial_state=np.zeros(N_STATE),
        identification_command_rms=1.0,
        description={"primary": "75^2/(s^2+2*0.35*75 s+75^2)",
                     "secondary": "1.2*157^2/(s^2+2*0.2*157 s+157^2)"},
    )


KIND = register_plant(PlantKind("thesis-sim", thesis_sim,
                                "thesis 7.6/7.8 simulation: error = P base + S u, 1 kHz"))
