"""The compiled open loop of every plant: one loop, dispatching on the plant's code.

``plant_step(code, pstate, pparams, base, command, outputs_out)`` calls the built-in kernel of
``code`` (the way :func:`design.controllers.controller_dispatch.controller_kernel` dispatches
on a controller code), so that the loops that call it are ordinary cached numba functions. A
plant registered with ``code = 0`` (its kernel defined outside this package) runs through
:func:`_open_loop_generic`, which takes the kernel as an argument: numba cannot cache such a
function, so it is compiled once in every process.

A multichannel plant (``Plant.multichannel``: its kernel takes arrays of base and command
channels) always registers with ``code = 0`` and runs through :func:`open_loop_multichannel`.
"""

from __future__ import annotations

import numba
import numpy as np

from design.plants.identified import CODE as IDENTIFIED_CODE
from design.plants.identified import identified_kernel
from design.plants.rig_twin_kernel import CODE as RIG_TWIN_CODE
from design.plants.rig_twin_kernel import rig_twin_kernel
from design.plants.thesis_sim import CODE as THESIS_SIM_CODE
from design.plants.thesis_sim import thesis_sim_kernel
from seatbase.kernel_cache import cached_kernel

BUILTIN_CODES = (THESIS_SIM_CODE, RIG_TWIN_CODE, IDENTIFIED_CODE)


@cached_kernel()
def plant_step(code, pstate, pparams, base_accel_m_s2, command, outputs_out):
    """Advance the built-in plant of ``code`` one sample (see :mod:`design.plants.base`).

    Parameters
    ----------
    code : int
        The plant's dispatch code (one of :data:`BUILTIN_CODES`; any other does nothing).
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
    if code == RIG_TWIN_CODE:
        rig_twin_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out)
    elif code == THESIS_SIM_CODE:
        thesis_sim_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out)
    elif code == IDENTIFIED_CODE:
        identified_kernel(pstate, pparams, base_accel_m_s2, command, outputs_out)


@cached_kernel()
def _open_loop_builtin(code, pstate, pparams, base, command, n_sensors):
    n = base.size
    out = np.zeros((n, n_sensors))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            out[k, c] = y[c]
        plant_step(code, pstate, pparams, base[k], command[k], y)
    return out


@numba.njit
def _open_loop_generic(kernel, pstate, pparams, base, command, n_sensors):
    # base[k], command[k]: numbers for a single-channel kernel, rows for a multichannel one
    n = base.shape[0]
    out = np.zeros((n, n_sensors))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            out[k, c] = y[c]
        kernel(pstate, pparams, base[k], command[k], y)
    return out


def open_loop(plant, pstate: np.ndarray, base: np.ndarray, command: np.ndarray) -> np.ndarray:
    """Run ``plant`` from ``pstate`` (mutated) over (n,) base and command; (n, sensors) out.

    Parameters
    ----------
    plant : Plant
        A single-channel plant.
    pstate : np.ndarray
        Its state (mutated).
    base : np.ndarray
        (n,) base acceleration in m/s^2.
    command : np.ndarray
        (n,) command in the plant's command unit.

    Returns
    -------
    np.ndarray
        (n, sensors) outputs, row k sampled at k (row 0 is zero).
    """
    n_sensors = len(plant.sensor_names)
    if plant.code in BUILTIN_CODES:
        return _open_loop_builtin(plant.code, pstate, plant.params, base, command, n_sensors)
    return _open_loop_generic(plant.kernel, pstate, plant.params, base, command, n_sensors)


def open_loop_multichannel(plant, pstate: np.ndarray, base: np.ndarray,
                           commands: np.ndarray) -> np.ndarray:
    """Run the multichannel ``plant`` from ``pstate`` (mutated) over base motion and commands.

    Parameters
    ----------
    plant : Plant
        A multichannel plant.
    pstate : np.ndarray
        Its state (mutated).
    base : np.ndarray
        (n, n_base) base motion (m/s^2, rad/s^2: the plant's ``base_names``).
    commands : np.ndarray
        (n, n_cmd) commands (made C-contiguous float64).

    Returns
    -------
    np.ndarray
        (n, sensors) outputs, row k sampled at k.
    """
    n_sensors = len(plant.sensor_names)
    return _open_loop_generic(plant.kernel, pstate, plant.params,
                              np.ascontiguousarray(base, dtype=float),
                              np.ascontiguousarray(commands, dtype=float), n_sensors)
