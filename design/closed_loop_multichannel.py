"""The multichannel closed loop: a multichannel plant and a multichannel (or ganged) controller.

Order within sample n, as in :mod:`design.closed_loop`: the sensors y(n) are read, the
controller (from ``switch_on_index`` on) turns the error sensors y_e(n) (``error_indices``), the
reference r(n) (n_ref,) and the measured frequency f(n) into the commands u(n) (n_cmd,), then
the plant advances over [n, n+1) with the base inputs b(n) (n_base,) and u(n) and returns
y(n+1). :func:`run_closed_loop_multichannel_probed` also stores chosen plant states at every
sample (each actuator's force and stroke velocity, for the drive power model).

A controller kind with ``channels == "multi"`` runs its array kernel
``kernel(state, params, errors, reference, frequency_hz, commands_out)``. A single-channel kind
runs *ganged*: its one error is the mean of the given error sensors, its reference the first
reference channel (NaN when there is none) and its one command goes to every actuator, i.e.
the actuators are driven alike (what every controller of the thesis does with the rig's two
actuators). :func:`ganged_secondary` is the single path such a controller sees (to design it on).

Both kernels are passed to the loop as first-class functions, so the loops are compiled once
per process and kernel pair (numba cannot cache a function that takes compiled functions as
arguments); the plant must be multichannel (``Plant.command_names`` or ``base_names`` longer
than one, array kernel; see :mod:`design.plants.base`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from seatbase.errors import InputError


@numba.njit
def _loop_multi(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                frequency_hz_track, reference, error_indices, switch_on_index, n_sensors, n_cmd,
                probe):
    n = base.shape[0]
    outputs = np.zeros((n, n_sensors))
    commands = np.zeros((n, n_cmd))
    probed = np.zeros((n, probe.size))
    y = np.zeros(n_sensors)
    e = np.zeros(error_indices.size)
    u = np.zeros(n_cmd)
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        if k >= switch_on_index:
            for i in range(error_indices.size):
                e[i] = y[error_indices[i]]
            ctrl_kernel(cstate, cparams, e, reference[k], frequency_hz_track[k], u)
        for j in range(n_cmd):
            commands[k, j] = u[j]
        plant_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, probed


@numba.njit
def _loop_ganged(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                 frequency_hz_track, reference, error_indices, switch_on_index, n_sensors, n_cmd,
                 probe):
    n = base.shape[0]
    outputs = np.zeros((n, n_sensors))
    commands = np.zeros((n, n_cmd))
    probed = np.zeros((n, probe.size))
    y = np.zeros(n_sensors)
    u = np.zeros(n_cmd)
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        if k >= switch_on_index:
            e = 0.0
            for i in range(error_indices.size):
                e += y[error_indices[i]]
            e /= error_indices.size
            r = reference[k, 0] if reference.shape[1] > 0 else math.nan
            u0 = ctrl_kernel(cstate, cparams, e, r, frequency_hz_track[k])
            for j in range(n_cmd):
                u[j] = u0
        for j in range(n_cmd):
            commands[k, j] = u[j]
        plant_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, probed


def _as_2d(values, n: int, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] != n:
        raise InputError(f"{name}: expected an (n, channels) array with n = {n}, "
                         f"got shape {np.shape(values)}")
    return np.ascontiguousarray(array)


def run_closed_loop_multichannel(controller, plant, pstate, base, frequency_hz_track, reference,
                                 error_indices, switch_on_index):
    """Run ``controller`` on the multichannel ``plant``; return (outputs, commands).

    Parameters
    ----------
    controller : a :class:`design.controllers.Controller`; a multichannel kind, or a
        single-channel kind run ganged (see the module docstring). Its state is mutated.
    plant : a multichannel :class:`design.plants.base.Plant`; ``pstate`` its state (mutated).
    base : (n, n_base) base inputs (m/s^2, rad/s^2: the plant's ``base_names``).
    frequency_hz_track : (n,) measured fundamental (Hz; NaN where none).
    reference : (n, n_ref) reference channels (NaN where none; n_ref may be 0).
    error_indices : the sensors that are the controller's errors, in its order.
    switch_on_index : first sample at which the controller runs (commands 0 before).

    Returns
    -------
    outputs (n, n_sensors) with row k the sensors at sample k, commands (n, n_cmd).
    """
    return run_closed_loop_multichannel_probed(controller, plant, pstate, base,
                                               frequency_hz_track, reference, error_indices,
                                               switch_on_index, ())[:2]


def run_closed_loop_multichannel_probed(controller, plant, pstate, base, frequency_hz_track,
                                        reference, error_indices, switch_on_index, probe):
    """:func:`run_closed_loop_multichannel` that also stores plant states, as
    :func:`design.closed_loop.run_closed_loop_probed` does: (outputs, commands, probed) with
    ``probed[k, j]`` = ``pstate[probe[j]]`` at sample k (the state the sensors of row k are read
    from; e.g. :func:`design.power.actuator_probe` of ``Plant.actuator_states``). Stores only:
    outputs and commands are exactly those of :func:`run_closed_loop_multichannel`.
    """
    if not plant.multichannel:
        raise InputError(f"plant {plant.name}: is single-channel (use design.closed_loop)")
    n = int(np.shape(base)[0]) if np.ndim(base) else 0
    base = _as_2d(base, n, "base")
    if base.shape[1] != len(plant.base_names):
        raise InputError(f"base: has {base.shape[1]} channels, plant {plant.name} has "
                         f"{len(plant.base_names)} ({', '.join(plant.base_names)})")
    freq = np.ascontiguousarray(frequency_hz_track, dtype=np.float64)
    if freq.shape != (n,):
        raise InputError(f"frequency_hz_track: expected shape ({n},), got {freq.shape}")
    ref = _as_2d(reference, n, "reference") if np.size(reference) else np.zeros((n, 0))
    idx = np.asarray(error_indices, dtype=np.int64).ravel()
    n_sensors = len(plant.sensor_names)
    if idx.size == 0 or np.any(idx < 0) or np.any(idx >= n_sensors):
        raise InputError(f"error_indices: {idx.tolist()} must name sensors 0..{n_sensors - 1}")
    n_cmd = len(plant.command_names)
    probe = np.ascontiguousarray(probe, dtype=np.int64).reshape(-1)
    if np.any(probe < 0) or np.any(probe >= pstate.size):
        raise InputError(f"closed loop: probed state indices must lie in 0..{pstate.size - 1}")
    args = (controller.state, controller.params, plant.kernel, pstate, plant.params, base, freq,
            ref, idx, int(switch_on_index), n_sensors, n_cmd, probe)
    if controller.multichannel:
        counts = controller.channel_counts
        if counts != (idx.size, n_cmd):
            raise InputError(f"controller {controller.name}: has {counts[0]} errors and "
                             f"{counts[1]} commands, the loop gives {idx.size} errors and plant "
                             f"{plant.name} takes {n_cmd} commands")
        if ref.shape[1] < controller.reference_count:
            raise InputError(f"reference: {ref.shape[1]} channels, controller {controller.name} "
                             f"reads {controller.reference_count}")
        return _loop_multi(controller.kernel, *args)
    return _loop_ganged(controller.kernel, *args)


def ganged_secondary(taps: np.ndarray) -> np.ndarray:
    """The single path (L,) a ganged controller sees: the mean over the errors of the sum over
    the actuators of S (n_err, n_cmd, L), i.e. mean error per unit of a command sent to all."""
    s = np.asarray(taps, dtype=float)
    if s.ndim != 3:
        raise InputError(f"secondary taps: expected (n_err, n_cmd, L), got shape {s.shape}")
    return s.sum(axis=1).mean(axis=0)
