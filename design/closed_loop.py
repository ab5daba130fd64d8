"""The compiled closed loop: plant kernel + controller kernel, one sample at a time.

Order within sample n: the sensors y(n) are read, the controller (from ``switch_on_index`` on)
turns the error sensor y_e(n), the reference r(n) and the measured frequency f(n) into the
command u(n), then the plant advances over [n, n+1) with the base acceleration b(n) and u(n)
and returns y(n+1). The loop is numba-compiled; for the project's own kernels
(``design.controllers.controller_kernel`` with ``thesis-sim`` or ``rig-twin``) a specialised
loop with the kernels bound at compile time is used, so that its machine code is cached on
disk (numba does not cache functions that take other compiled functions as arguments).
Numba invalidates a cached function only when its own source file changes, not when a kernel it
inlines does: after editing a plant or controller kernel, touch this file (or delete its
``__pycache__/closed_loop.*.nbi``/``.nbc``) so the loops are recompiled.
"""

from __future__ import annotations

import numba
import numpy as np

from design.controllers.kernel import controller_kernel
from design.plants import rig_twin_kernel, thesis_sim_kernel


@numba.njit(cache=True)
def _loop_generic(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                  frequency_hz_track, reference, error_sensor_index, switch_on_index,
                  n_sensors, record_lo, record_hi, record_every):
    n = base.size
    outputs = np.zeros((n, n_sensors))
    commands = np.zeros(n)
    n_rec = (n + record_every - 1) // record_every if record_hi > record_lo else 0
    trace = np.zeros((n_rec, max(record_hi - record_lo, 0)))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        u = 0.0
        if k >= switch_on_index:
            u = ctrl_kernel(cstate, cparams, y[error_sensor_index], reference[k],
                            frequency_hz_track[k])
        commands[k] = u
        if n_rec > 0 and k % record_every == 0:
            for j in range(record_hi - record_lo):
                trace[k // record_every, j] = cstate[record_lo + j]
        plant_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, trace


@numba.njit(cache=True)
def _loop_rig(cstate, cparams, pstate, pparams, base, frequency_hz_track, reference,
              error_sensor_index, switch_on_index, record_lo, record_hi, record_every):
    n = base.size
    outputs = np.zeros((n, 4))
    commands = np.zeros(n)
    n_rec = (n + record_every - 1) // record_every if record_hi > record_lo else 0
    trace = np.zeros((n_rec, max(record_hi - record_lo, 0)))
    y = np.zeros(4)
    for k in range(n):
        for c in range(4):
            outputs[k, c] = y[c]
        u = 0.0
        if k >= switch_on_index:
            u = controller_kernel(cstate, cparams, y[error_sensor_index], reference[k],
                                  frequency_hz_track[k])
        commands[k] = u
        if n_rec > 0 and k % record_every == 0:
            for j in range(record_hi - record_lo):
                trace[k // record_every, j] = cstate[record_lo + j]
        rig_twin_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, trace


@numba.njit(cache=True)
def _loop_sim(cstate, cparams, pstate, pparams, base, frequency_hz_track, reference,
              error_sensor_index, switch_on_index, record_lo, record_hi, record_every):
    n = base.size
    outputs = np.zeros((n, 1))
    commands = np.zeros(n)
    n_rec = (n + record_every - 1) // record_every if record_hi > record_lo else 0
    trace = np.zeros((n_rec, max(record_hi - record_lo, 0)))
    y = np.zeros(1)
    for k in range(n):
        outputs[k, 0] = y[0]
        u = 0.0
        if k >= switch_on_index:
            u = controller_kernel(cstate, cparams, y[error_sensor_index], reference[k],
                                  frequency_hz_track[k])
        commands[k] = u
        if n_rec > 0 and k % record_every == 0:
            for j in range(record_hi - record_lo):
                trace[k // record_every, j] = cstate[record_lo + j]
        thesis_sim_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, trace


def run_closed_loop(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                    frequency_hz_track, reference, error_sensor_index, switch_on_index,
                    n_sensors: int | None = None, record=(0, 0), record_every: int = 10):
    """Run the closed loop over the record; return (outputs (n, sensors), commands (n,), trace).

    ``cstate``/``pstate`` are mutated in place. ``frequency_hz_track`` and ``reference`` are
    (n,) arrays (NaN where missing). ``record`` = (lo, hi): ``cstate[lo:hi]`` is stored every
    ``record_every`` samples in ``trace`` (tap-weight trajectories).
    """
    base = np.ascontiguousarray(base, dtype=np.float64)
    freq = np.ascontiguousarray(frequency_hz_track, dtype=np.float64)
    ref = np.ascontiguousarray(reference, dtype=np.float64)
    if not (base.ndim == 1 and freq.shape == base.shape and ref.shape == base.shape):
        raise ValueError("base, frequency_hz_track and reference must be (n,) arrays")
    lo, hi = int(record[0]), int(record[1])
    args = (int(error_sensor_index), int(switch_on_index), lo, hi, max(int(record_every), 1))
    if ctrl_kernel is controller_kernel and plant_kernel is rig_twin_kernel:
        return _loop_rig(cstate, cparams, pstate, pparams, base, freq, ref, *args)
    if ctrl_kernel is controller_kernel and plant_kernel is thesis_sim_kernel:
        return _loop_sim(cstate, cparams, pstate, pparams, base, freq, ref, *args)
    if n_sensors is None:
        raise ValueError("n_sensors is needed for a plant kernel other than the built-in ones")
    return _loop_generic(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base, freq,
                         ref, args[0], args[1], int(n_sensors), lo, hi, args[4])


def run_closed_loop_python(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                           frequency_hz_track, reference, error_sensor_index, switch_on_index,
                           n_sensors: int):
    """The same loop in plain Python/numpy (the kernels' ``py_func``): the speed baseline."""
    ctrl = getattr(ctrl_kernel, "py_func", ctrl_kernel)
    plant = getattr(plant_kernel, "py_func", plant_kernel)
    n = len(base)
    outputs = np.zeros((n, n_sensors))
    commands = np.zeros(n)
    y = np.zeros(n_sensors)
    for k in range(n):
        outputs[k] = y
        u = 0.0
        if k >= switch_on_index:
            u = ctrl(cstate, cparams, y[error_sensor_index], reference[k], frequency_hz_track[k])
        commands[k] = u
        plant(pstate, pparams, base[k], u, y)
    return outputs, commands
