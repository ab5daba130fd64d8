"""The compiled closed loop: plant kernel + controller kernel, one sample at a time.

Order within sample n: the sensors y(n) are read, the controller (from ``switch_on_index`` on)
turns the error sensor y_e(n), the reference r(n) and the measured frequency f(n) into the
command u(n), then the plant advances over [n, n+1) with the base acceleration b(n) and u(n)
and returns y(n+1). An optional command path (:func:`command_path`: a gain and two first-order
all-pass sections) sits between the controller and the plant, so that the true secondary path
can differ from the one the controller was designed on (robustness maps, drift sweeps); the
recorded command is the controller's. For the built-in controller kinds and plants the loop
calls the two dispatching kernels
(:func:`design.controllers.controller_dispatch.controller_kernel` on the controller's code,
:func:`design.plants.plant_dispatch.plant_step` on the plant's code), so one cached compilation
serves every pair. A controller or plant whose kernel lives outside this package
runs through :func:`_loop_generic`, which takes both kernels as arguments and is compiled once
per process (numba cannot cache functions that take other compiled functions as arguments).
:func:`run_closed_loop_probed` also stores chosen plant states at every sample (the actuator
force and stroke velocity the drive power model needs): stores only, the loop's arithmetic is
the same.
"""

from __future__ import annotations

import numba
import numpy as np

from design.controllers.controller_dispatch import controller_kernel
from design.plants.plant_dispatch import BUILTIN_CODES, plant_step
from seatbase.errors import InputError
from seatbase.kernel_cache import cached_kernel


@cached_kernel(inline="always")
def _through_path(path, path_state, u):
    """One sample of the command path: two all-pass sections (c + z^-1)/(1 + c z^-1), gain."""
    x = u
    for i in range(2):
        c = path[2 + i]
        y = c * x + path_state[2 * i] - c * path_state[2 * i + 1]
        path_state[2 * i] = x
        path_state[2 * i + 1] = y
        x = y
    return path[1] * x


def command_path(gain_db: float, phase_deg: float, frequency_hz: float,
                 fs_hz: float) -> np.ndarray:
    """Coefficients [enabled, gain, c1, c2] of a command path with gain ``gain_db`` and phase
    ``phase_deg`` at ``frequency_hz`` (the true S = path x the designed one there).

    The phase is realised as a lag L = (-phase) mod 360 deg split over two first-order
    all-pass sections, each with phase -2 atan(k tan(w/2)) and k = tan(L/4) / tan(w/2),
    c = (1 - k) / (1 + k): exact at ``frequency_hz``, causal, unit gain at every frequency.
    """
    if not (np.isfinite(gain_db) and np.isfinite(phase_deg)):
        raise InputError("command path: gain and phase errors must be finite")
    if not 0.0 < frequency_hz < 0.5 * fs_hz:
        raise InputError(f"command path: {frequency_hz:g} Hz must lie in (0, fs/2)")
    lag = np.radians((-phase_deg) % 360.0)
    k = np.tan(lag / 4.0) / np.tan(np.pi * frequency_hz / fs_hz)
    c = (1.0 - k) / (1.0 + k)
    return np.array([1.0, 10.0 ** (gain_db / 20.0), c, c])


NO_COMMAND_PATH = np.zeros(4)


@cached_kernel()
def _loop_builtin(cstate, cparams, plant_code, pstate, pparams, base, frequency_hz_track,
                  reference, error_sensor_index, switch_on_index, n_sensors, record_lo,
                  record_hi, record_every, path, path_state, probe):
    n = base.size
    outputs = np.zeros((n, n_sensors))
    probed = np.zeros((n, probe.size))
    commands = np.zeros(n)
    n_rec = (n + record_every - 1) // record_every if record_hi > record_lo else 0
    trace = np.zeros((n_rec, max(record_hi - record_lo, 0)))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        u = 0.0
        if k >= switch_on_index:
            u = controller_kernel(cstate, cparams, y[error_sensor_index], reference[k],
                                  frequency_hz_track[k])
        commands[k] = u
        if n_rec > 0 and k % record_every == 0:
            for j in range(record_hi - record_lo):
                trace[k // record_every, j] = cstate[record_lo + j]
        if path[0] != 0.0:
            u = _through_path(path, path_state, u)
        plant_step(plant_code, pstate, pparams, base[k], u, y)
    return outputs, commands, trace, probed


@numba.njit
def _loop_generic(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                  frequency_hz_track, reference, error_sensor_index, switch_on_index,
                  n_sensors, record_lo, record_hi, record_every, path, path_state, probe):
    n = base.size
    outputs = np.zeros((n, n_sensors))
    probed = np.zeros((n, probe.size))
    commands = np.zeros(n)
    n_rec = (n + record_every - 1) // record_every if record_hi > record_lo else 0
    trace = np.zeros((n_rec, max(record_hi - record_lo, 0)))
    y = np.zeros(n_sensors)
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        u = 0.0
        if k >= switch_on_index:
            u = ctrl_kernel(cstate, cparams, y[error_sensor_index], reference[k],
                            frequency_hz_track[k])
        commands[k] = u
        if n_rec > 0 and k % record_every == 0:
            for j in range(record_hi - record_lo):
                trace[k // record_every, j] = cstate[record_lo + j]
        if path[0] != 0.0:
            u = _through_path(path, path_state, u)
        plant_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, trace, probed


def run_closed_loop(controller, plant, pstate, base, frequency_hz_track, reference,
                    error_sensor_index, switch_on_index, record=(0, 0), record_every: int = 10,
                    path: np.ndarray = NO_COMMAND_PATH):
    """Run ``controller`` on ``plant`` over the record; return (outputs, commands, trace).

    ``controller.state`` and ``pstate`` are mutated in place. ``frequency_hz_track`` and
    ``reference`` are (n,) arrays (NaN where missing). ``record`` = (lo, hi):
    ``controller.state[lo:hi]`` is stored every ``record_every`` samples in ``trace``
    (tap-weight trajectories). ``path``: a :func:`command_path` between the controller
    and the plant (default: none). Outputs are (n, sensors), commands (n,).
    """
    return run_closed_loop_probed(controller, plant, pstate, base, frequency_hz_track,
                                  reference, error_sensor_index, switch_on_index, (),
                                  record, record_every, path)[:3]


def run_closed_loop_probed(controller, plant, pstate, base, frequency_hz_track, reference,
                           error_sensor_index, switch_on_index, probe, record=(0, 0),
                           record_every: int = 10, path: np.ndarray = NO_COMMAND_PATH):
    """:func:`run_closed_loop` that also stores plant states: (outputs, commands, trace,
    probed), ``probed[k, j]`` = ``pstate[probe[j]]`` at sample k (the state the sensors of
    row k are read from; e.g. the actuator force and stroke velocity of
    ``Plant.actuator_states``). The loop computes exactly what :func:`run_closed_loop` does.
    """
    base = np.ascontiguousarray(base, dtype=np.float64)
    freq = np.ascontiguousarray(frequency_hz_track, dtype=np.float64)
    ref = np.ascontiguousarray(reference, dtype=np.float64)
    if not (base.ndim == 1 and freq.shape == base.shape and ref.shape == base.shape):
        raise ValueError("base, frequency_hz_track and reference must be (n,) arrays")
    probe = np.ascontiguousarray(probe, dtype=np.int64).reshape(-1)
    if np.any(probe < 0) or np.any(probe >= pstate.size):
        raise InputError(f"closed loop: probed state indices must lie in 0..{pstate.size - 1}")
    lo, hi = int(record[0]), int(record[1])
    tail = (int(error_sensor_index), int(switch_on_index), len(plant.sensor_names), lo, hi,
            max(int(record_every), 1), np.ascontiguousarray(path, dtype=np.float64), np.zeros(4),
            probe)
    if controller.kernel is controller_kernel and plant.code in BUILTIN_CODES:
        return _loop_builtin(controller.state, controller.params, plant.code, pstate,
                             plant.params, base, freq, ref, *tail)
    return _loop_generic(controller.kernel, controller.state, controller.params, plant.kernel,
                         pstate, plant.params, base, freq, ref, *tail)


def run_closed_loop_python(controller, plant, pstate, base, frequency_hz_track, reference,
                           error_sensor_index, switch_on_index):
    """The same loop in plain Python/numpy (the kernels' ``py_func``): the speed baseline."""
    ctrl = getattr(controller.kernel, "py_func", controller.kernel)
    step = getattr(plant.kernel, "py_func", plant.kernel)
    n = len(base)
    outputs = np.zeros((n, len(plant.sensor_names)))
    commands = np.zeros(n)
    y = np.zeros(len(plant.sensor_names))
    for k in range(n):
        outputs[k] = y
        u = 0.0
        if k >= switch_on_index:
            u = ctrl(controller.state, controller.params, y[error_sensor_index], reference[k],
                     frequency_hz_track[k])
        commands[k] = u
        step(pstate, plant.params, base[k], u, y)
    return outputs, commands
