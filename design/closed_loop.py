"""The compiled closed loop: plant kernel + controller kernel, one sample at a time.

One loop for every plant and every controller kind. Order within sample n: the sensors y(n)
are read, the controller (from ``switch_on_index`` on) turns its errors e(n), the reference
row r(n) (n_ref,) and the measured frequency f(n) into its commands c(n), then the plant
advances over [n, n+1) with the base inputs b(n) (n_base,) and its commands u(n) and returns
y(n+1). Every controller kernel has the one array interface ``kernel(state, params, errors,
reference, frequency_hz, commands_out)``; a single-channel kind is its (1, 1) case.

Between the sensors and the controller, and between the controller and the plant, sits a
fixed :class:`Mixing`: controller error i is the mean of the sensors ``error_groups[i]`` and
plant command j is controller command ``command_sources[j]``. A controller with as many errors
and commands as the loop gives runs through the identity; a one-command controller on a plant
with several actuators runs *ganged* (:func:`ganged_mixing`: its error is the mean of the given
sensors, its command goes to every actuator, what every controller of the thesis does with the
rig's two actuators; :func:`ganged_secondary` is the single path it sees, to design it on).

An optional command path (:func:`command_path`: a gain and two first-order all-pass sections,
on every plant command) sits between the mixing and the plant, so that the true secondary path
can differ from the one the controller was designed on (robustness maps, drift sweeps); the
recorded commands are those before it. The loop can store chosen plant states at every sample
(``probe``: the actuator force and stroke velocity the drive power model needs) and a slice of
the controller state every ``record_every`` samples (``record``: weight trajectories): stores
only, the arithmetic is the same.

For the built-in controller kinds on the built-in (single-command) plants the loop calls the
two dispatching kernels (:func:`design.controllers.controller_dispatch.controller_kernel` on
the controller's code, :func:`design.plants.plant_dispatch.plant_step` on the plant's code), so
one cached compilation serves every pair. Any other pair (a kind or a plant registered outside
this package, a multichannel plant) runs through :func:`_loop_generic`, which takes both
kernels as arguments and is compiled once per process (numba cannot cache functions that take
other compiled functions as arguments); a single-channel plant's scalar kernel is adapted to
arrays there (:func:`_array_plant`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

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


@dataclass(frozen=True)
class Mixing:
    """The fixed mixing between the loop's sensors and commands and the controller's.

    Attributes
    ----------
    error_groups : (n_err, g) sensor indices; controller error i = mean of the g sensors of
        row i (g = 1: the sensor itself, exactly).
    command_sources : (n_plant_cmd,) controller command index of each plant command.
    """

    error_groups: np.ndarray
    command_sources: np.ndarray

    @property
    def counts(self) -> tuple[int, int]:
        """(controller errors, controller commands at least) this mixing needs."""
        return int(self.error_groups.shape[0]), int(self.command_sources.max()) + 1


def identity_mixing(error_sensors, n_cmd: int) -> Mixing:
    """Controller error i = sensor ``error_sensors[i]``, plant command j = controller's j."""
    groups = np.asarray(error_sensors, dtype=np.int64).reshape(-1, 1)
    return Mixing(groups, np.arange(int(n_cmd), dtype=np.int64))


def ganged_mixing(error_sensors, n_cmd: int) -> Mixing:
    """One error (the mean of ``error_sensors``) and one command sent to all ``n_cmd``."""
    groups = np.asarray(error_sensors, dtype=np.int64).reshape(1, -1)
    return Mixing(groups, np.zeros(int(n_cmd), dtype=np.int64))


def ganged_secondary(taps: np.ndarray) -> np.ndarray:
    """The single path (L,) a ganged controller sees: the mean over the errors of the sum over
    the actuators of S (n_err, n_cmd, L), i.e. mean error per unit of a command sent to all."""
    s = np.asarray(taps, dtype=float)
    if s.ndim != 3:
        raise InputError(f"secondary taps: expected (n_err, n_cmd, L), got shape {s.shape}")
    return s.sum(axis=1).mean(axis=0)


# The two loops below differ only in how they call the kernels (dispatch by code, or
# first-class functions); the helpers are written out in both, which measured faster than
# inlined numba helpers (benchmarks/closed_loop_speed.py).
@cached_kernel()
def _loop_builtin(cstate, cparams, plant_code, pstate, pparams, base, frequency_hz_track,
                  reference, groups, sources, n_ctrl_cmd, switch_on_index, n_sensors, trace,
                  record_lo, record_every, path, path_state, probe):
    n = base.shape[0]
    outputs = np.zeros((n, n_sensors))
    probed = np.zeros((n, probe.size))
    commands = np.zeros((n, sources.size))
    y = np.zeros(n_sensors)
    e = np.zeros(groups.shape[0])
    uc = np.zeros(n_ctrl_cmd)
    u = np.zeros(sources.size)
    g = groups.shape[1]
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        if k >= switch_on_index:
            for i in range(groups.shape[0]):
                s = y[groups[i, 0]]
                for j in range(1, g):
                    s += y[groups[i, j]]
                e[i] = s if g == 1 else s / g
            controller_kernel(cstate, cparams, e, reference[k], frequency_hz_track[k], uc)
        for j in range(sources.size):
            u[j] = uc[sources[j]]
            commands[k, j] = u[j]
        if trace.shape[0] > 0 and k % record_every == 0:
            for j in range(trace.shape[1]):
                trace[k // record_every, j] = cstate[record_lo + j]
        if path[0] != 0.0:
            for j in range(u.size):
                u[j] = _through_path(path, path_state[j], u[j])
        plant_step(plant_code, pstate, pparams, base[k, 0], u[0], y)
    return outputs, commands, probed


@numba.njit
def _loop_generic(ctrl_kernel, cstate, cparams, plant_kernel, pstate, pparams, base,
                  frequency_hz_track, reference, groups, sources, n_ctrl_cmd, switch_on_index,
                  n_sensors, trace, record_lo, record_every, path, path_state, probe):
    n = base.shape[0]
    outputs = np.zeros((n, n_sensors))
    probed = np.zeros((n, probe.size))
    commands = np.zeros((n, sources.size))
    y = np.zeros(n_sensors)
    e = np.zeros(groups.shape[0])
    uc = np.zeros(n_ctrl_cmd)
    u = np.zeros(sources.size)
    g = groups.shape[1]
    for k in range(n):
        for c in range(n_sensors):
            outputs[k, c] = y[c]
        for j in range(probe.size):
            probed[k, j] = pstate[probe[j]]
        if k >= switch_on_index:
            for i in range(groups.shape[0]):
                s = y[groups[i, 0]]
                for j in range(1, g):
                    s += y[groups[i, j]]
                e[i] = s if g == 1 else s / g
            ctrl_kernel(cstate, cparams, e, reference[k], frequency_hz_track[k], uc)
        for j in range(sources.size):
            u[j] = uc[sources[j]]
            commands[k, j] = u[j]
        if trace.shape[0] > 0 and k % record_every == 0:
            for j in range(trace.shape[1]):
                trace[k // record_every, j] = cstate[record_lo + j]
        if path[0] != 0.0:
            for j in range(u.size):
                u[j] = _through_path(path, path_state[j], u[j])
        plant_kernel(pstate, pparams, base[k], u, y)
    return outputs, commands, probed


@functools.cache
def _array_plant(kernel):
    """The array form (base (1,), command (1,)) of a single-channel plant's scalar kernel."""

    @numba.njit
    def step(pstate, pparams, base, command, outputs_out):
        kernel(pstate, pparams, base[0], command[0], outputs_out)

    return step


def _as_2d(values, n: int, name: str) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] != n:
        raise InputError(f"{name}: expected an (n,) or (n, channels) array with n = {n}, "
                         f"got shape {np.shape(values)}")
    return np.ascontiguousarray(array)


def loop_mixing(controller, plant, error_sensors) -> Mixing:
    """The mixing a controller runs through on ``plant`` with ``error_sensors`` (sensor
    indices): the identity when its channel counts are (errors given, plant commands); ganged
    when it has one error and one command; else an InputError naming both."""
    idx = np.asarray(error_sensors, dtype=np.int64).reshape(-1)
    n_cmd = len(plant.command_names)
    counts = controller.channel_counts
    if counts == (idx.size, n_cmd):
        return identity_mixing(idx, n_cmd)
    if counts == (1, 1):
        return ganged_mixing(idx, n_cmd)
    raise InputError(f"controller {controller.name}: has {counts[0]} errors and {counts[1]} "
                     f"commands, the loop gives {idx.size} errors and plant {plant.name} "
                     f"takes {n_cmd} commands")


def run_closed_loop(controller, plant, pstate, base, frequency_hz_track, reference,
                    error_sensors, switch_on_index, record=(0, 0), record_every: int = 10,
                    path: np.ndarray = NO_COMMAND_PATH, mixing: Mixing | None = None):
    """Run ``controller`` on ``plant`` over the record; return (outputs, commands, trace).

    Parameters
    ----------
    controller : a :class:`design.controllers.Controller` (state mutated in place).
    plant : a :class:`design.plants.base.Plant`; ``pstate`` its state (mutated).
    base : (n,) or (n, n_base) base inputs (m/s^2, rad/s^2: the plant's ``base_names``).
    frequency_hz_track : (n,) measured fundamental (Hz; NaN where none).
    reference : (n,) or (n, n_ref) reference channels (NaN where none; n_ref may be 0).
    error_sensors : a sensor index, or the sensor indices that are the controller's errors.
    switch_on_index : first sample at which the controller runs (commands 0 before).
    record : (lo, hi): ``controller.state[lo:hi]`` is stored every ``record_every`` samples
        in ``trace`` (tap-weight trajectories).
    path : a :func:`command_path` between the controller and the plant (default: none).
    mixing : the :class:`Mixing` (default :func:`loop_mixing`: identity or ganged).

    Returns
    -------
    outputs (n, n_sensors) with row k the sensors at sample k; commands (n,) on a plant with
    one command, else (n, n_cmd); trace (n_rec, hi - lo).
    """
    return run_closed_loop_probed(controller, plant, pstate, base, frequency_hz_track,
                                  reference, error_sensors, switch_on_index, (), record,
                                  record_every, path, mixing)[:3]


def run_closed_loop_probed(controller, plant, pstate, base, frequency_hz_track, reference,
                           error_sensors, switch_on_index, probe, record=(0, 0),
                           record_every: int = 10, path: np.ndarray = NO_COMMAND_PATH,
                           mixing: Mixing | None = None):
    """:func:`run_closed_loop` that also stores plant states: (outputs, commands, trace,
    probed), ``probed[k, j]`` = ``pstate[probe[j]]`` at sample k (the state the sensors of
    row k are read from; e.g. :func:`design.power.actuator_probe` of
    ``Plant.actuator_states``). The loop computes exactly what :func:`run_closed_loop` does.
    """
    n = int(np.shape(base)[0]) if np.ndim(base) else 0
    base = _as_2d(base, n, "base")
    if base.shape[1] != len(plant.base_names):
        raise InputError(f"base: has {base.shape[1]} channels, plant {plant.name} has "
                         f"{len(plant.base_names)} ({', '.join(plant.base_names)})")
    freq = np.ascontiguousarray(frequency_hz_track, dtype=np.float64)
    if freq.shape != (n,):
        raise InputError(f"frequency_hz_track: expected shape ({n},), got {freq.shape}")
    ref = _as_2d(reference, n, "reference") if np.size(reference) else np.zeros((n, 0))
    idx = np.asarray(error_sensors, dtype=np.int64).reshape(-1)
    n_sensors = len(plant.sensor_names)
    if idx.size == 0 or np.any(idx < 0) or np.any(idx >= n_sensors):
        raise InputError(f"error sensors: {idx.tolist()} must name sensors 0..{n_sensors - 1}")
    if controller.multichannel and ref.shape[1] < controller.reference_count:
        raise InputError(f"reference: {ref.shape[1]} channels, controller {controller.name} "
                         f"reads {controller.reference_count}")
    mix = mixing if mixing is not None else loop_mixing(controller, plant, idx)
    n_cmd = len(plant.command_names)
    n_err, n_ctrl_cmd = controller.channel_counts
    if (mix.command_sources.size != n_cmd or mix.counts[0] != n_err
            or mix.counts[1] > n_ctrl_cmd or np.any(mix.error_groups >= n_sensors)):
        raise InputError(f"mixing: {mix.counts[0]} errors from sensors of {plant.name}, "
                         f"{mix.command_sources.size} commands to it ({n_cmd}), from "
                         f"controller {controller.name} ({n_err} errors, {n_ctrl_cmd} commands)")
    probe = np.ascontiguousarray(probe, dtype=np.int64).reshape(-1)
    if np.any(probe < 0) or np.any(probe >= pstate.size):
        raise InputError(f"closed loop: probed state indices must lie in 0..{pstate.size - 1}")
    lo, hi = int(record[0]), int(record[1])
    every = max(int(record_every), 1)
    trace = np.zeros(((n + every - 1) // every, hi - lo) if hi > lo else (0, 0))
    tail = (ref, np.ascontiguousarray(mix.error_groups, dtype=np.int64),
            np.ascontiguousarray(mix.command_sources, dtype=np.int64),
            n_ctrl_cmd, int(switch_on_index), n_sensors, trace, lo, every,
            np.ascontiguousarray(path, dtype=np.float64), np.zeros((n_cmd, 4)), probe)
    if (controller.kernel is controller_kernel and plant.code in BUILTIN_CODES
            and not plant.multichannel):
        outputs, commands, probed = _loop_builtin(controller.state, controller.params,
                                                  plant.code, pstate, plant.params, base, freq,
                                                  *tail)
    else:
        plant_kernel = plant.kernel if plant.multichannel else _array_plant(plant.kernel)
        outputs, commands, probed = _loop_generic(controller.kernel, controller.state,
                                                  controller.params, plant_kernel, pstate,
                                                  plant.params, base, freq, *tail)
    return outputs, commands[:, 0] if n_cmd == 1 else commands, trace, probed


def run_closed_loop_python(controller, plant, pstate, base, frequency_hz_track, reference,
                           error_sensor_index, switch_on_index):
    """The same loop (a single-channel plant, identity mixing) in plain Python/numpy (the
    kernels' ``py_func``): the speed baseline."""
    ctrl = getattr(controller.kernel, "py_func", controller.kernel)
    step = getattr(plant.kernel, "py_func", plant.kernel)
    n = len(base)
    outputs = np.zeros((n, len(plant.sensor_names)))
    commands = np.zeros(n)
    y = np.zeros(len(plant.sensor_names))
    e = np.zeros(1)
    u = np.zeros(1)
    ref = np.asarray(reference, dtype=float).reshape(n, -1)
    for k in range(n):
        outputs[k] = y
        if k >= switch_on_index:
            e[0] = y[error_sensor_index]
            ctrl(controller.state, controller.params, e, ref[k], frequency_hz_track[k], u)
        commands[k] = u[0]
        step(pstate, plant.params, base[k], u[0], y)
    return outputs, commands
