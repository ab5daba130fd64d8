"""The benchmark harness: (scenario, controller, seed) -> a plain result record.

For each run: the scenario is resolved once into a case (:mod:`.benchmark_case`: the scenario,
its plant, the plant at switch-on, content keys); S and P are identified off-line on the plant
(:mod:`design.benchmark.identification`, cached by content); the controller is designed by its
registered kind's default rules (``ControllerKind.benchmark_options``); then the compiled
closed loop runs (:func:`closed_loop`, the one place that calls the loops) and, with the same
seed (same sensor noise), the uncontrolled plant; the record is built by
:mod:`design.benchmark.record`. Everything is a pure function of (scenario, controller, seed); a
scenario may be given by name or as a :class:`Scenario` (e.g. a shipped one with other plant
options).

A multichannel scenario (a plant with several commands or base channels, ``rig-twin-pitch``)
is the same kind of case: S (n_err, n_cmd, L) and P (n_err, n_base, L) are identified at the
scenario's ``error_sensors``; a multichannel kind (``channels == "multi"``) takes every error
and drives every actuator; a single-channel kind runs *ganged* (the actuators driven alike, as
every controller of the thesis drives the rig's two), designed on the path it sees
(:func:`.benchmark_case.design_paths`) with the scenario's ``error_sensor`` (the pan centre's
heave) as its error. Its record has the single-channel record's fields for every sensor plus
``error_sensors``, ``command_names``, ``ganged`` and the command peak and r.m.s. per channel;
it has no bound (:mod:`.bound`: single-channel plants only).
"""

from __future__ import annotations

import dataclasses
import inspect
import time
from dataclasses import dataclass

import numpy as np

from design.benchmark import benchmark_case as bc
from design.benchmark.benchmark_case import BenchmarkCase, make_case, reference_signal
from design.benchmark.bound import BOUND_TAPS
from design.benchmark.record import build_record, power_results
from design.closed_loop import NO_COMMAND_PATH, command_path, run_closed_loop_probed
from design.controllers import CONTROLLER_KINDS, controller_kind, design_controller
from design.plants import PLANT_KINDS, Plant
from design.power import actuator_probe
from design.scenarios import Scenario, get_scenario, shipped_scenarios
from seatbase.errors import InputError

MAX_TRACE = 64
TRACE_EVERY = 10
# the kinds a multichannel scenario runs when asked for "all": the multichannel kinds and, for
# comparison, single-channel kinds driving both actuators alike: the narrow-band FXLMS on tones,
# the broadband FXLMS and the LQG (the ganged forms of the multichannel broadband kinds) on a
# random base
GANGED_COMPARISON = ("fxlms",)
GANGED_COMPARISON_RANDOM = ("fxlms-broadband", "lqg")
# multichannel kinds without a reference that model a random disturbance too (the LQG's
# broadband model from P when the scenario has no tones): run on a random base as well
RANDOM_BASE_MODEL_KINDS = ("lqg-mc",)
resolve_scenario = bc.resolve_scenario


def controller_names() -> tuple[str, ...]:
    """The registered single-channel controller kinds, sorted (the benchmark's ``all``; the
    multichannel kinds run on multichannel plants, :mod:`design.closed_loop`)."""
    return tuple(sorted(name for name, kind in CONTROLLER_KINDS.items()
                        if kind.channels == "single"))


def controllers_for(scenario: str | Scenario) -> tuple[str, ...]:
    """The controllers the benchmark's ``all`` runs on ``scenario``: every single-channel kind
    on a single-channel plant; on a multichannel plant every multichannel kind that applies
    (the broadband FXLMS only on a random base, the narrow-band ones only on tones, the LQG on
    both) and the ganged single-channel comparison."""
    scenario = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    if not scenario_plant(scenario).multichannel:
        return controller_names()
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


def _check_channels(case: BenchmarkCase, controller: str) -> None:
    """A multichannel kind on a single-channel plant is refused (one line)."""
    if controller_kind(controller).channels == "multi" and not case.multichannel:
        raise InputError(f"controller {controller}: a multichannel kind, but scenario "
                         f"{case.scenario.name}'s plant {case.scenario.plant} is "
                         "single-channel")


def check_controller(name: str) -> str:
    """Validate a controller name (one-line InputError listing the known ones)."""
    if name not in CONTROLLER_KINDS:
        raise InputError(f"unknown controller {name!r} (known: "
                         f"{', '.join(controller_names())}, all)")
    return name


def scenario_plant(scenario: str | Scenario) -> Plant:
    """The plant of a scenario, with its options (built once per process for plain options)."""
    scenario = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    return bc.plant_of(scenario.plant, scenario.plant_options)


def _case(scenario: str | Scenario | BenchmarkCase, seed: int) -> BenchmarkCase:
    if isinstance(scenario, BenchmarkCase):
        if scenario.seed != int(seed):
            raise InputError(f"seed {seed} given for a case of seed {scenario.seed}")
        return scenario
    return make_case(scenario, seed)


def scenario_paths(scenario: str | Scenario | BenchmarkCase, seed: int):
    """(S, P, {sensor: S taps}) of a scenario's plant at switch-on, cached by content
    (:func:`.benchmark_case.identified_paths`)."""
    return bc.identified_paths(_case(scenario, seed))


def uncontrolled(scenario: str | Scenario | BenchmarkCase, seed: int) -> np.ndarray:
    """The plant's outputs without control (same base and sensor noise as the controlled run),
    shared by every controller of a (scenario, seed); read-only."""
    return bc.uncontrolled(_case(scenario, seed))


def table_base(plant: Plant, scenario: Scenario, seed: int) -> np.ndarray:
    """The base acceleration the table really produces for the scenario's demand (m/s^2) on
    ``plant`` (:func:`.benchmark_case.table_base`)."""
    case = make_case(scenario, seed)
    if case.plant is not plant:
        case = dataclasses.replace(case, plant=plant, key=f"{case.key}#{id(plant)}")
    return bc.table_base(case)


def design_for(scenario: str | Scenario | BenchmarkCase, controller: str, seed: int,
               base_rms: float, overrides: dict | None = None):
    """Design ``controller`` for ``scenario`` (or a resolved case) by its default rules on the
    identified paths (:func:`.benchmark_case.design_paths`); ``overrides`` replace fields of the
    kind's options (e.g. ``{"step_size": 1e-3}``)."""
    case = _case(scenario, seed)
    _check_channels(case, controller)
    kind = controller_kind(controller)
    options = kind.benchmark_options(case.scenario, case.plant, float(base_rms))
    if overrides:
        options = dataclasses.replace(options, **overrides)
    secondary, primary = bc.design_paths(case, kind.channels == "multi")
    return design_controller(controller, secondary, primary, options)


def with_realism(scenario: Scenario, realism: str | None) -> Scenario:
    """The scenario on the rig twin of ``realism`` ("validated", "ideal"; None: unchanged, as
    for a plant whose builder has no ``realism`` option)."""
    kind = PLANT_KINDS.get(scenario.plant)
    if (realism is None or kind is None
            or "realism" not in inspect.signature(kind.build).parameters):
        return scenario
    return dataclasses.replace(scenario, plant_options={**scenario.plant_options,
                                                        "realism": realism})


@dataclass(frozen=True)
class RunData:
    """Arrays of one run (for plots); ``record`` is the plain result."""

    scenario: Scenario
    fs_hz: float
    sensor_names: tuple[str, ...]
    off: np.ndarray
    on: np.ndarray
    commands: np.ndarray
    trace: np.ndarray
    trace_every: int
    record: dict


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def run_controller(case: BenchmarkCase, controller_name: str, controller):
    """The controller of a run, reset: ``controller`` (it must be of kind ``controller_name``)
    or, when None, the kind designed by its default rules for the case (at the r.m.s. of the
    base demand)."""
    if controller is None:
        rms = float(np.std(bc.excitation(case).base_m_s2))
        controller = design_for(case, controller_name, case.seed, rms)
    elif controller.name != controller_name:
        raise InputError(f"controller: a {controller.name!r} controller given "
                         f"for a {controller_name!r} run")
    controller.reset()
    return controller


def secondary_path_error(scenario: Scenario, fs_hz: float,
                         secondary_error: tuple[float, float] | None):
    """The command path of a (gain_db, phase_deg) secondary-path error at the first target of
    the first segment (:func:`design.closed_loop.command_path`, on every command);
    :data:`design.closed_loop.NO_COMMAND_PATH` when there is none."""
    if secondary_error is None:
        return NO_COMMAND_PATH
    return command_path(float(secondary_error[0]), float(secondary_error[1]),
                        scenario.segments[0].frequencies_hz[0], fs_hz)


def closed_loop(case: BenchmarkCase, ctrl, errors: tuple[str, ...], path: np.ndarray):
    """Run the compiled closed loop of the case with ``ctrl`` (reset) at the ``errors``
    sensors (one, or the multichannel kind's several), from the plant at rest; the one place
    the benchmark calls the loop. Returns (outputs, commands, weight trace, probed actuator
    states, plant state at the end); the trace is empty on a multichannel plant."""
    plant = case.plant
    base = bc.table_base(case)
    reference = reference_signal(plant, base, case.seed)
    pstate = plant.new_state(case.seed)
    probe = actuator_probe(plant.actuator_states)
    frequency = bc.excitation(case).fundamental_hz
    record = (0, 0)
    if not case.multichannel:
        lo, hi = ctrl.weights_range
        record = (lo, min(hi, lo + MAX_TRACE))
    on, commands, trace, probed = run_closed_loop_probed(
        ctrl, plant, pstate, base, frequency, reference, [plant.sensor_index(s) for s in errors],
        case.switch_on, probe, record=record, record_every=TRACE_EVERY, path=path)
    return on, commands, trace, probed, pstate


def simulate_run(scenario: str | Scenario | BenchmarkCase, controller_name: str,
                 seed: int = 0, controller=None,
                 secondary_error: tuple[float, float] | None = None) -> RunData:
    """Run one (scenario, controller, seed) and compute its record; keep the arrays.

    ``scenario`` is a name, a :class:`Scenario` or a resolved :class:`BenchmarkCase` (of
    ``seed``). ``controller`` runs a given controller object (e.g.
    ``Runtime.load(...).controller`` of an exported CONTROLLER.json) instead of the one
    designed by the default rules; it must be of kind ``controller_name``.
    ``secondary_error`` = (gain_db, phase_deg): the true secondary path differs from the
    plant's by this gain and phase at the first target of the first segment
    (:func:`design.closed_loop.command_path`), the model error of a robustness map
    (single-channel plants).
    """
    t0 = time.perf_counter()
    check_controller(controller_name)
    case = _case(scenario, _check_seed(seed))
    _check_channels(case, controller_name)
    scenario, plant = case.scenario, case.plant
    exc = bc.excitation(case)
    ctrl = run_controller(case, controller_name, controller)
    multi = controller_kind(controller_name).channels == "multi"
    errors = tuple(scenario.error_sensors) if multi else (scenario.error_sensor,)
    path = secondary_path_error(scenario, plant.fs_hz, secondary_error)
    on, commands, trace, probed, pstate = closed_loop(case, ctrl, errors, path)
    off = bc.uncontrolled(case)
    record = build_record(scenario, controller_name, case.seed, plant, exc, off, on, commands,
                          plant.counters(pstate), ctrl, case.switch_on)
    record.update(power_results(scenario, plant, exc, probed, case.switch_on))
    if case.multichannel:
        after = commands[case.switch_on:]
        record.update({
            "error_sensors": list(errors),
            "ganged": not multi,
            "command_names": list(plant.command_names),
            "command_peak_per_channel": np.max(np.abs(after), axis=0).tolist(),
            "command_rms_per_channel": np.sqrt(np.mean(after**2, axis=0)).tolist(),
        })
    else:
        record.update(bc.bound(case))
        record["bound_taps"] = BOUND_TAPS
    if secondary_error is not None:
        record["secondary_error"] = {"gain_db": float(secondary_error[0]),
                                     "phase_deg": float(secondary_error[1])}
    record["wall_s"] = time.perf_counter() - t0
    return RunData(scenario, plant.fs_hz, plant.sensor_names, off, on, commands, trace,
                   TRACE_EVERY, record)


def run(scenario: str | Scenario, controller: str, seed: int = 0) -> dict:
    """Pure function (scenario name or Scenario, controller name, seed) -> plain record."""
    return simulate_run(scenario, controller, seed).record


def run_suite(scenarios, controllers, seed: int = 0, progress=None) -> list[dict]:
    """Run every (scenario, controller) pair; ``progress`` is called after each run."""
    out = []
    for s in scenarios:
        for c in controllers:
            out.append(run(s, c, seed))
            if progress is not None:
                progress(s, c)
    return out


def suite_names() -> tuple[str, ...]:
    """Names of the shipped scenarios (``datasets/scenarios/*.toml``), sorted."""
    return tuple(shipped_scenarios())
