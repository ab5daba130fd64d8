"""The benchmark harness: (scenario, controller, seed) -> a plain result record.

For each run: build the scenario's plant; identify S and P off-line on it
(:mod:`design.benchmark.identification`); design the controller by its registered kind's
default rules (``ControllerKind.benchmark_options``); then run the compiled closed loop
(:mod:`design.closed_loop`) and, with the same seed (same sensor noise), the uncontrolled
plant; the record is built by :mod:`design.benchmark.record`. Everything is a pure function of
(scenario, controller, seed); a scenario may be given by name or as a :class:`Scenario`
(e.g. a shipped one with other plant options), and the identification and uncontrolled runs
are cached by the scenario's content, not its name.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from design.benchmark.bound import BOUND_TAPS, bound_db
from design.benchmark.identification import identify_paths
from design.benchmark.record import build_record, power_results
from design.closed_loop import NO_COMMAND_PATH, command_path, run_closed_loop_probed
from design.controllers import CONTROLLER_KINDS, controller_kind, design_controller
from design.plants import PLANT_KINDS, Plant, build_plant, resolve_plant
from design.plants.shaker_table import actual_base
from design.power import actuator_probe
from design.scenarios import Scenario, base_signal, get_scenario, shipped_scenarios
from seatbase.errors import InputError

MAX_TRACE = 64
TRACE_EVERY = 10
_CACHE_SIZE = 32


def controller_names() -> tuple[str, ...]:
    """The registered single-channel controller kinds, sorted (the benchmark's ``all``; the
    multichannel kinds run on multichannel plants, :mod:`design.closed_loop`)."""
    return tuple(sorted(name for name, kind in CONTROLLER_KINDS.items()
                        if kind.channels == "single"))


def controllers_for(scenario: Scenario) -> tuple[str, ...]:
    """The controllers the benchmark's ``all`` runs on ``scenario``: every single-channel kind
    on a single-channel plant; on a multichannel plant the multichannel kinds that apply and
    the ganged comparison (:func:`design.benchmark.multichannel.multichannel_controllers`)."""
    if scenario_plant(scenario).multichannel:
        from design.benchmark.multichannel import multichannel_controllers

        return multichannel_controllers(scenario)
    return controller_names()


def _check_channels(scenario: Scenario, controller: str) -> None:
    """A multichannel kind on a single-channel plant is refused (one line)."""
    if (controller_kind(controller).channels == "multi"
            and not scenario_plant(scenario).multichannel):
        raise InputError(f"controller {controller}: a multichannel kind, but scenario "
                         f"{scenario.name}'s plant {scenario.plant} is single-channel")


def check_controller(name: str) -> str:
    """Validate a controller name (one-line InputError listing the known ones)."""
    if name not in CONTROLLER_KINDS:
        raise InputError(f"unknown controller {name!r} (known: "
                         f"{', '.join(controller_names())}, all)")
    return name


def resolve_scenario(scenario: str | Scenario, plant: str | None = None) -> Scenario:
    """A :class:`Scenario` from a shipped name or a SCENARIO.toml (or the scenario itself),
    run on ``plant`` (a registered name or a PLANT.toml) instead of its own when given.

    On a plant that has not the scenario's error sensor but one sensor only (an identified
    plant's ``error``), that sensor is the error sensor.
    """
    scenario = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    if plant is not None and plant != scenario.plant:
        kind, options = resolve_plant(plant)
        scenario = dataclasses.replace(scenario, plant=kind, plant_options=options)
    sensors = _plant(scenario.plant, scenario.plant_options).sensor_names
    if scenario.error_sensor not in sensors:
        if len(sensors) != 1:
            raise InputError(f"scenario {scenario.name}: plant {scenario.plant} has no sensor "
                             f"{scenario.error_sensor!r} (has: {', '.join(sensors)})")
        scenario = dataclasses.replace(scenario, error_sensor=sensors[0])
    return scenario


_PLANTS: dict[str, Plant] = {}


def _file_stamp(path) -> list | None:
    """(size, mtime) of a plant's file, so that an edited PLANT.toml is read again."""
    if not isinstance(path, str) or not os.path.isfile(path):
        return None
    stat = os.stat(path)
    return [stat.st_size, stat.st_mtime_ns]


def _plant(name: str, options: dict) -> Plant:
    """``build_plant(name, **options)``, built once per process for options that are plain
    JSON (a plant is read only: every run starts from ``Plant.new_state``); an identified plant
    reads its files and P's recording once, not at every run of a robustness map or sweep."""
    try:
        key = json.dumps([name, options, _file_stamp(options.get("file"))], sort_keys=True)
    except TypeError:  # options holding objects (an Occupant): built every time
        return build_plant(name, **dict(options))
    if key not in _PLANTS:
        if len(_PLANTS) >= _CACHE_SIZE:
            _PLANTS.pop(next(iter(_PLANTS)))
        _PLANTS[key] = build_plant(name, **dict(options))
    return _PLANTS[key]


def scenario_plant(scenario: str | Scenario) -> Plant:
    """The plant of a scenario, with its options."""
    scenario = scenario if isinstance(scenario, Scenario) else get_scenario(scenario)
    return _plant(scenario.plant, scenario.plant_options)


def _initial_plant(scenario: Scenario) -> Plant:
    """The plant as it is at switch-on (before any mass change), used for identification."""
    options = dict(scenario.plant_options)
    options.pop("mass_change", None)
    options.pop("damper_drift_per_s", None)
    return _plant(scenario.plant, options)


class _ContentCache:
    """A small cache keyed by a scenario's content (its fields as canonical JSON) and a seed."""

    def __init__(self, compute):
        self._compute = compute
        self._values: dict[tuple[str, int], object] = {}

    def __call__(self, scenario: Scenario, seed: int):
        key = (json.dumps(dataclasses.asdict(scenario), sort_keys=True, default=str), seed)
        if key not in self._values:
            if len(self._values) >= _CACHE_SIZE:
                self._values.pop(next(iter(self._values)))
            self._values[key] = self._compute(scenario, seed)
        return self._values[key]


def _identify(scenario: Scenario, seed: int):
    plant = _initial_plant(scenario)
    if plant.design_paths is not None:   # the plant comes with its models (identified plant)
        secondary, primary = plant.design_paths
        return secondary, primary, {plant.sensor_names[0]: plant.true_secondary_taps}
    return identify_paths(plant, scenario.error_sensor, scenario.secondary_taps, seed)


def table_base(plant: Plant, scenario: Scenario, seed: int) -> np.ndarray:
    """The base acceleration the table really produces for the scenario's demand (m/s^2):
    the demand itself, or the validated rig twin's table motion
    (:mod:`design.plants.shaker_table`)."""
    return actual_base(plant, base_signal(scenario, seed, plant.fs_hz).base_m_s2, seed)


def _uncontrolled_run(scenario: Scenario, seed: int) -> np.ndarray:
    plant = scenario_plant(scenario)
    base = table_base(plant, scenario, seed)
    off = plant.simulate(base, np.zeros(base.size), seed=seed)
    off.setflags(write=False)
    return off


def reference_signal(plant: Plant, base_m_s2: np.ndarray, seed: int) -> np.ndarray:
    """The reference accelerometer(s) on the table: the table's actual base motion
    (:func:`table_base`; (n, n_base) on a multichannel plant) with the plant's sensor noise
    (seeded)."""
    rng = np.random.default_rng(int(seed) + 104729)
    return base_m_s2 + plant.sensor_noise_rms * rng.standard_normal(np.shape(base_m_s2))


def _optimum(scenario: Scenario, seed: int) -> dict:
    plant = scenario_plant(scenario)
    exc = base_signal(scenario, seed, plant.fs_hz)
    taps = scenario_paths(scenario, seed)[2]
    return bound_db(scenario, plant, exc, uncontrolled(scenario, seed),
                    table_base(plant, scenario, seed), taps,
                    round(scenario.switch_on_s * plant.fs_hz))


scenario_paths = _ContentCache(_identify)
"""(S, P, {sensor: S taps}) of a scenario's plant at switch-on, cached per (scenario, seed):
identified off-line by white noise, or the plant's own models (an identified plant)."""
uncontrolled = _ContentCache(_uncontrolled_run)
"""The plant's outputs without control (same base and sensor noise as the controlled run),
shared by every controller of a (scenario, seed); read-only."""
optimum = _ContentCache(_optimum)
"""``bound_db`` and ``bound_out_of_sample_db`` of a (scenario, seed): the causal Wiener optimum
(:mod:`.bound`)."""


def design_for(scenario: str | Scenario, controller: str, seed: int, base_rms: float,
               overrides: dict | None = None):
    """Design ``controller`` for ``scenario`` by its default rules on the identified paths;
    ``overrides`` replace fields of the kind's options (e.g. ``{"step_size": 1e-3}``)."""
    scenario = resolve_scenario(scenario)
    _check_channels(scenario, controller)
    if scenario_plant(scenario).multichannel:
        from design.benchmark.multichannel import design_multichannel

        return design_multichannel(scenario, controller, int(seed), base_rms, overrides)
    kind = controller_kind(controller)
    secondary, primary, _ = scenario_paths(scenario, int(seed))
    options = kind.benchmark_options(scenario, scenario_plant(scenario), float(base_rms))
    if overrides:
        options = dataclasses.replace(options, **overrides)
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


def run_controller(scenario: Scenario, controller_name: str, seed: int, controller, exc):
    """The controller of a run, reset: ``controller`` (it must be of kind ``controller_name``)
    or, when None, the kind designed by its default rules for the scenario (at the base's
    r.m.s., ``exc.base_m_s2``)."""
    if controller is None:
        controller = design_for(scenario, controller_name, seed, float(np.std(exc.base_m_s2)))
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


def simulate_run(scenario: str | Scenario, controller_name: str, seed: int = 0,
                 controller=None, secondary_error: tuple[float, float] | None = None) -> RunData:
    """Run one (scenario, controller, seed) and compute its record; keep the arrays.

    ``controller`` runs a given controller object (e.g. ``Runtime.load(...).controller`` of an
    exported CONTROLLER.json) instead of the one designed by the default rules; it must be of
    kind ``controller_name``. ``secondary_error`` = (gain_db, phase_deg): the true secondary
    path differs from the plant's by this gain and phase at the first target of the first
    segment (:func:`design.closed_loop.command_path`), the model error of a robustness map.
    """
    t0 = time.perf_counter()
    scenario = resolve_scenario(scenario)
    check_controller(controller_name)
    _check_channels(scenario, controller_name)
    seed = _check_seed(seed)
    plant = scenario_plant(scenario)
    path = secondary_path_error(scenario, plant.fs_hz, secondary_error)
    if plant.multichannel:
        from design.benchmark.multichannel import simulate_run_multichannel

        return simulate_run_multichannel(scenario, controller_name, seed, controller, path,
                                         secondary_error)
    fs = plant.fs_hz
    exc = base_signal(scenario, seed, fs)
    base = table_base(plant, scenario, seed)
    reference = reference_signal(plant, base, seed)
    ctrl = run_controller(scenario, controller_name, seed, controller, exc)
    switch_on = round(scenario.switch_on_s * fs)
    lo, hi = ctrl.weights_range
    hi = min(hi, lo + MAX_TRACE)
    pstate = plant.new_state(seed)
    on, commands, trace, probed = run_closed_loop_probed(
        ctrl, plant, pstate, base, exc.fundamental_hz, reference,
        plant.sensor_index(scenario.error_sensor), switch_on,
        actuator_probe(plant.actuator_states), record=(lo, hi), record_every=TRACE_EVERY,
        path=path)
    off = uncontrolled(scenario, seed)
    record = build_record(scenario, controller_name, seed, plant, exc, off, on, commands,
                          plant.counters(pstate), ctrl, switch_on)
    record.update(power_results(scenario, plant, exc, probed, switch_on))
    record.update(optimum(scenario, seed))
    record["bound_taps"] = BOUND_TAPS
    if secondary_error is not None:
        record["secondary_error"] = {"gain_db": float(secondary_error[0]),
                                     "phase_deg": float(secondary_error[1])}
    record["wall_s"] = time.perf_counter() - t0
    return RunData(scenario, fs, plant.sensor_names, off, on, commands, trace, TRACE_EVERY,
                   record)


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
