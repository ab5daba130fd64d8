"""The benchmark of a multichannel scenario: a plant with several commands or base channels
(``rig-twin-pitch``: the pan in heave and pitch, front and rear actuators, base in heave and
pitch).

For each run, as for a single-channel scenario (:mod:`.harness`): the scenario's plant; S
(n_err, n_cmd, L) and P (n_err, n_base, L) identified off-line on it at the scenario's
``error_sensors`` (:func:`design.benchmark.identification.identify_multichannel_paths`, cached
by the scenario's content); the controller designed by its kind's default rules; then the
multichannel closed loop (:mod:`design.closed_loop`) and, with the same seed, the
uncontrolled plant. A multichannel kind (``channels == "multi"``) takes every error and drives
every actuator; a single-channel kind runs *ganged* (the actuators driven alike, as every
controller of the thesis drives the rig's two), designed on the path it sees
(:func:`design.closed_loop.ganged_secondary`) with the scenario's
``error_sensor`` (the pan centre's heave) as its error. The record has the single-channel
record's fields (:func:`.record.build_record`) for every sensor, the derived
``seat_pan_heave`` and ``seat_pan_pitch`` included, plus ``error_sensors``, ``command_names``,
``ganged``, the command peak and r.m.s. per channel, and the electrical power of the drives
(:func:`.record.power_results` on each actuator's own force and stroke velocity, summed over
the actuators).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from design.benchmark.harness import (
    TRACE_EVERY,
    RunData,
    _ContentCache,
    _initial_plant,
    check_controller,
    reference_signal,
    run_controller,
    scenario_plant,
)
from design.benchmark.identification import identify_multichannel_paths
from design.benchmark.record import build_record, power_results
from design.closed_loop import NO_COMMAND_PATH, ganged_secondary, run_closed_loop_probed
from design.controllers import CONTROLLER_KINDS, controller_kind, design_controller
from design.plants.shaker_table import actual_base_multichannel
from design.power import actuator_probe
from design.scenarios import Scenario, base_signal, base_signal_multichannel
from seatbase.errors import InputError
from sysid.mimo import MimoPath
from sysid.paths import PathModel

# the kinds a multichannel scenario runs when asked for "all": the multichannel kinds and, for
# comparison, single-channel kinds driving both actuators alike: the narrow-band FXLMS on tones,
# the broadband FXLMS and the LQG (the ganged forms of the multichannel broadband kinds) on a
# random base
GANGED_COMPARISON = ("fxlms",)
GANGED_COMPARISON_RANDOM = ("fxlms-broadband", "lqg")
# multichannel kinds without a reference that model a random disturbance too (the LQG's
# broadband model from P when the scenario has no tones): run on a random base as well
RANDOM_BASE_MODEL_KINDS = ("lqg-mc",)


def multichannel_controllers(scenario: Scenario) -> tuple[str, ...]:
    """The controllers a multichannel scenario runs for ``all``: every multichannel kind that
    applies (the broadband FXLMS only on a random base, the narrow-band ones only on tones, the
    LQG on both) and the ganged single-channel comparison."""
    names = []
    for name, kind in sorted(CONTROLLER_KINDS.items()):
        if kind.channels != "multi":
            continue
        applies = (kind.uses_reference or name in RANDOM_BASE_MODEL_KINDS
                   if scenario.random_base else not kind.uses_reference)
        if applies:
            names.append(name)
    return tuple(names) + (GANGED_COMPARISON_RANDOM if scenario.random_base
                           else GANGED_COMPARISON)


def _check_scenario(scenario: Scenario):
    plant = scenario_plant(scenario)
    if not scenario.error_sensors:
        raise InputError(f"scenario {scenario.name}: a multichannel plant ({plant.name}) needs "
                         "error_sensors (e.g. [\"seat_pan_front\", \"seat_pan_rear\"])")
    for sensor in (*scenario.error_sensors, scenario.error_sensor):
        plant.sensor_index(sensor)
    return plant


def _identify(scenario: Scenario, seed: int):
    plant = _initial_plant(scenario)
    s_taps, p_taps = identify_multichannel_paths(plant, scenario.error_sensors,
                                                 scenario.secondary_taps, seed)
    outputs = tuple(scenario.error_sensors)
    return (MimoPath(plant.fs_hz, tuple(plant.command_names), outputs, s_taps),
            MimoPath(plant.fs_hz, tuple(plant.base_names), outputs, p_taps))


multichannel_paths = _ContentCache(_identify)
"""(S, P) :class:`MimoPath` of a multichannel scenario's plant at its error sensors, cached per
(scenario, seed)."""


def _ganged_paths(scenario: Scenario, seed: int):
    """The single path a ganged controller sees (command to all actuators -> the pan centre's
    heave, the mean of the error sensors) and the heave base's path to it."""
    secondary, primary = multichannel_paths(scenario, seed)
    fs = secondary.fs_hz
    s = PathModel(kind="fir", fs_hz=fs, input="command", output=scenario.error_sensor,
                  taps=ganged_secondary(secondary.taps))
    p = PathModel(kind="fir", fs_hz=fs, input=primary.inputs[0], output=scenario.error_sensor,
                  taps=np.asarray(primary.taps)[:, 0, :].mean(axis=0))
    return s, p


def design_multichannel(scenario: Scenario, controller_name: str, seed: int,
                        base_rms: float, overrides: dict | None = None):
    """Design ``controller_name`` for the multichannel ``scenario`` by its default rules: on S
    and P at the error sensors (a multichannel kind) or on the ganged path (a single-channel
    kind); ``overrides`` replace fields of the kind's options."""

    kind = controller_kind(controller_name)
    plant = scenario_plant(scenario)
    options = kind.benchmark_options(scenario, plant, float(base_rms))
    if overrides:
        options = dataclasses.replace(options, **overrides)
    if kind.channels == "multi":
        secondary, primary = multichannel_paths(scenario, seed)
    else:
        secondary, primary = _ganged_paths(scenario, seed)
    return design_controller(controller_name, secondary, primary, options)


def _uncontrolled_run(scenario: Scenario, seed: int) -> np.ndarray:
    plant = scenario_plant(scenario)
    demand = base_signal_multichannel(scenario, seed, plant.fs_hz)
    base = actual_base_multichannel(plant, demand, seed)
    off = plant.simulate(base, np.zeros((base.shape[0], len(plant.command_names))), seed=seed)
    off.setflags(write=False)
    return off


uncontrolled_multichannel = _ContentCache(_uncontrolled_run)
"""The multichannel plant's outputs without control (same base and noise), per (scenario,
seed); read-only."""


def simulate_run_multichannel(scenario: Scenario, controller_name: str, seed: int = 0,
                              controller=None, path=NO_COMMAND_PATH,
                              secondary_error=None) -> RunData:
    """Run one (multichannel scenario, controller, seed); see the module docstring. ``path``:
    the command path of the ``secondary_error`` (gain_db, phase_deg) on every command."""
    t0 = time.perf_counter()
    check_controller(controller_name)
    plant = _check_scenario(scenario)
    fs = plant.fs_hz
    exc = base_signal(scenario, seed, fs)
    demand = base_signal_multichannel(scenario, seed, fs)
    base = actual_base_multichannel(plant, demand, seed)
    ctrl = run_controller(scenario, controller_name, seed, controller, exc)
    multi = controller_kind(controller_name).channels == "multi"
    errors = scenario.error_sensors if multi else (scenario.error_sensor,)
    switch_on = round(scenario.switch_on_s * fs)
    pstate = plant.new_state(seed)
    on, commands, _, probed = run_closed_loop_probed(
        ctrl, plant, pstate, base, exc.fundamental_hz, reference_signal(plant, base, seed),
        [plant.sensor_index(s) for s in errors], switch_on, actuator_probe(plant.actuator_states),
        path=path)
    off = uncontrolled_multichannel(scenario, seed)
    record = build_record(scenario, controller_name, seed, plant, exc, off, on, commands,
                          plant.counters(pstate), ctrl, switch_on)
    record.update(power_results(scenario, plant, exc, probed, switch_on))
    after = commands[switch_on:]
    record.update({
        "error_sensors": list(errors),
        "ganged": not multi,
        "command_names": list(plant.command_names),
        "command_peak_per_channel": np.max(np.abs(after), axis=0).tolist(),
        "command_rms_per_channel": np.sqrt(np.mean(after**2, axis=0)).tolist(),
    })
    if secondary_error is not None:
        record["secondary_error"] = {"gain_db": float(secondary_error[0]),
                                     "phase_deg": float(secondary_error[1])}
    record["wall_s"] = time.perf_counter() - t0
    return RunData(scenario, fs, plant.sensor_names, off, on, commands, np.zeros((0, 0)),
                   TRACE_EVERY, record)
