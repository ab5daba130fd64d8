"""One benchmark case: a scenario resolved ONCE, with its plant, and everything of it that does
not depend on the controller, cached by content.

:func:`make_case` resolves a (scenario, seed) into a :class:`BenchmarkCase` (a frozen record:
the resolved scenario, its plant, the plant at switch-on, the seed and the content keys). The
design, the run and the bound all take that case (:mod:`design.benchmark.harness`). Single- and
multichannel scenarios are the same kind of case; what differs is data (the plant's command and
base channels, the scenario's error sensors), read by :func:`identified_paths`,
:func:`design_paths`, :func:`table_base` and :func:`uncontrolled`.

Caches (per process, bounded): plants by their builder options (a plant is read only: every
run starts from ``Plant.new_state``); the identified paths by the content of what they depend
on (the plant at switch-on, its error sensors, the FIR length and the seed: not the scenario's
tones or the controller); the base signals, the uncontrolled run and the bound by the
scenario's content and the seed. A cached value is the value computed without the cache.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass

import numpy as np

from design.benchmark.bound import bound_db
from design.benchmark.identification import identify_multichannel_paths, identify_paths
from design.closed_loop import ganged_secondary
from design.plants import Plant, build_plant, resolve_plant, simulate
from design.plants.shaker_table import actual_base, actual_base_multichannel
from design.scenarios import Scenario, base_signal, base_signal_multichannel, get_scenario
from seatbase.errors import InputError
from sysid.mimo import MimoPath
from sysid.paths import PathModel

CACHE_SIZE = 32


class ContentCache:
    """A small first-in first-out cache of computed values keyed by content (a string)."""

    def __init__(self, size: int = CACHE_SIZE):
        self._size = size
        self._values: dict[str, object] = {}

    def get(self, key: str | None, compute):
        """The value of ``key``, computed by ``compute()`` the first time; a None key (content
        that is not plain JSON) is computed every time."""
        if key is None:
            return compute()
        if key not in self._values:
            if len(self._values) >= self._size:
                self._values.pop(next(iter(self._values)))
            self._values[key] = compute()
        return self._values[key]

    def clear(self) -> None:
        """Forget every value (the next call computes again)."""
        self._values.clear()


PLANTS = ContentCache()
PATHS = ContentCache()
SIGNALS = ContentCache()
UNCONTROLLED = ContentCache()
BOUNDS = ContentCache()
CACHES = (PLANTS, PATHS, SIGNALS, UNCONTROLLED, BOUNDS)


def clear_caches() -> None:
    """Empty every cache of the benchmark (for tests: the next case computes everything)."""
    for cache in CACHES:
        cache.clear()


def _file_stamp(path) -> list | None:
    """(size, mtime) of a plant's file, so that an edited PLANT.toml is read again."""
    if not isinstance(path, str) or not os.path.isfile(path):
        return None
    stat = os.stat(path)
    return [stat.st_size, stat.st_mtime_ns]


def content_key(*parts) -> str | None:
    """Canonical JSON of ``parts``; None when they are not plain JSON (e.g. plant options
    holding an Occupant object): what depends on them is computed every time."""
    try:
        return json.dumps(parts, sort_keys=True)
    except TypeError:
        return None


def _plant_key(name: str, options: dict) -> str | None:
    """The content key of a plant's builder options (and its file's stamp)."""
    return content_key(name, options, _file_stamp(options.get("file")))


def plant_of(name: str, options: dict) -> Plant:
    """``build_plant(name, **options)``, built once per process for the same options (an
    identified plant reads its files and P's recording once, not at every case)."""
    key = _plant_key(name, options)
    if key is None:
        return build_plant(name, **dict(options))
    return PLANTS.get(key, lambda: build_plant(name, **dict(options)))


def initial_options(scenario: Scenario) -> dict:
    """The plant options at switch-on (before any mass change or damper drift)."""
    options = dict(scenario.plant_options)
    options.pop("mass_change", None)
    options.pop("damper_drift_per_s", None)
    return options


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
    sensors = plant_of(scenario.plant, scenario.plant_options).sensor_names
    if scenario.error_sensor not in sensors:
        if len(sensors) != 1:
            raise InputError(f"scenario {scenario.name}: plant {scenario.plant} has no sensor "
                             f"{scenario.error_sensor!r} (has: {', '.join(sensors)})")
        scenario = dataclasses.replace(scenario, error_sensor=sensors[0])
    return scenario


@dataclass(frozen=True)
class BenchmarkCase:
    """A resolved (scenario, seed) of the benchmark.

    Attributes
    ----------
    scenario : the resolved scenario (its error sensor one of the plant's).
    seed : the run's seed (base signal, sensor noise, identification noise).
    plant : the scenario's plant with its options (mass change and drift included).
    initial_plant : the plant at switch-on, on which S and P are identified.
    key : content key of (scenario, seed): base signals, uncontrolled run, bound (None: not
        plain JSON, nothing cached).
    paths_key : content key of the identification (initial plant, error sensors, FIR length,
        seed; None: not cached).
    """

    scenario: Scenario
    seed: int
    plant: Plant
    initial_plant: Plant
    key: str | None
    paths_key: str | None

    @property
    def multichannel(self) -> bool:
        """True on a plant with several command or base channels."""
        return self.plant.multichannel

    @property
    def fs_hz(self) -> float:
        """Sampling rate of the plant (Hz)."""
        return self.plant.fs_hz

    @property
    def switch_on(self) -> int:
        """Sample at which the controller is switched on."""
        return round(self.scenario.switch_on_s * self.plant.fs_hz)


def make_case(scenario: str | Scenario, seed: int, plant: str | None = None) -> BenchmarkCase:
    """Resolve ``scenario`` (:func:`resolve_scenario`) once into a :class:`BenchmarkCase`;
    a multichannel plant needs the scenario's ``error_sensors`` (one-line InputError)."""
    scenario = resolve_scenario(scenario, plant)
    seed = int(seed)
    built = plant_of(scenario.plant, scenario.plant_options)
    errors = (tuple(scenario.error_sensors) if built.multichannel
              else (scenario.error_sensor,))
    if built.multichannel:
        if not scenario.error_sensors:
            raise InputError(f"scenario {scenario.name}: a multichannel plant ({built.name}) "
                             "needs error_sensors (e.g. [\"seat_pan_front\", "
                             "\"seat_pan_rear\"])")
        for sensor in (*errors, scenario.error_sensor):
            built.sensor_index(sensor)
    options = initial_options(scenario)
    recording = scenario.recorded_base[0] if scenario.recorded_base else None
    key = content_key(dataclasses.asdict(scenario), _file_stamp(recording),
                      _file_stamp(options.get("file")), seed)
    paths_key = content_key(scenario.plant, options, _file_stamp(options.get("file")), errors,
                            scenario.secondary_taps, seed)
    return BenchmarkCase(scenario, seed, built, plant_of(scenario.plant, options), key,
                         paths_key)


def excitation(case: BenchmarkCase):
    """The scenario's base demand (:func:`design.scenarios.base_signal`), cached."""
    return SIGNALS.get(case.key and "exc" + case.key,
                       lambda: base_signal(case.scenario, case.seed, case.fs_hz))


def table_base(case: BenchmarkCase) -> np.ndarray:
    """The base acceleration the table really produces for the scenario's demand (m/s^2):
    the demand itself, or the validated rig twin's table motion
    (:mod:`design.plants.shaker_table`); (n, n_base) on a multichannel plant. Shared by the
    runs of the case: not to be written to."""
    def compute():
        if case.multichannel:
            demand = base_signal_multichannel(case.scenario, case.seed, case.fs_hz)
            base = actual_base_multichannel(case.plant, demand, case.seed)
        else:
            base = actual_base(case.plant, excitation(case).base_m_s2, case.seed)
        return np.array(base, dtype=float)

    return SIGNALS.get(case.key and "base" + case.key, compute)


def reference_signal(plant: Plant, base_m_s2: np.ndarray, seed: int) -> np.ndarray:
    """The reference accelerometer(s) on the table: the table's actual base motion
    (:func:`table_base`; (n, n_base) on a multichannel plant) with the plant's sensor noise
    (seeded)."""
    rng = np.random.default_rng(int(seed) + 104729)
    return base_m_s2 + plant.sensor_noise_rms * rng.standard_normal(np.shape(base_m_s2))


def _identify(case: BenchmarkCase):
    plant = case.initial_plant
    scenario = case.scenario
    if case.multichannel:
        s_taps, p_taps = identify_multichannel_paths(plant, scenario.error_sensors,
                                                     scenario.secondary_taps, case.seed)
        outputs = tuple(scenario.error_sensors)
        return (MimoPath(plant.fs_hz, tuple(plant.command_names), outputs, s_taps),
                MimoPath(plant.fs_hz, tuple(plant.base_names), outputs, p_taps), {})
    if plant.design_paths is not None:   # the plant comes with its models (identified plant)
        secondary, primary = plant.design_paths
        return secondary, primary, {plant.sensor_names[0]: plant.true_secondary_taps}
    return identify_paths(plant, scenario.error_sensor, scenario.secondary_taps, case.seed)


def identified_paths(case: BenchmarkCase):
    """(S, P, {sensor: S taps}) of the case's plant at switch-on at its error sensor(s):
    identified off-line by white noise (:mod:`.identification`), or the plant's own models (an
    identified plant); on a multichannel plant S and P are :class:`sysid.mimo.MimoPath` at the
    error sensors and the map is empty. Cached by :attr:`BenchmarkCase.paths_key`."""
    return PATHS.get(case.paths_key, lambda: _identify(case))


def design_paths(case: BenchmarkCase, multichannel_kind: bool):
    """(S, P) a controller is designed on: the identified paths; on a multichannel plant, for
    a single-channel kind, the path it sees driving every actuator alike (to the pan centre's
    heave, the scenario's ``error_sensor``: the mean of the error sensors) and the heave base's
    path to it."""
    secondary, primary, _ = identified_paths(case)
    if not case.multichannel or multichannel_kind:
        return secondary, primary
    fs = secondary.fs_hz
    error = case.scenario.error_sensor
    s = PathModel(kind="fir", fs_hz=fs, input="command", output=error,
                  taps=ganged_secondary(secondary.taps))
    p = PathModel(kind="fir", fs_hz=fs, input=primary.inputs[0], output=error,
                  taps=np.asarray(primary.taps)[:, 0, :].mean(axis=0))
    return s, p


def zero_command(case: BenchmarkCase, n: int) -> np.ndarray:
    """A command at rest over ``n`` samples: (n,), or (n, n_cmd) on a multichannel plant."""
    return np.zeros((n, len(case.plant.command_names)) if case.multichannel else n)


def uncontrolled(case: BenchmarkCase) -> np.ndarray:
    """The plant's outputs without control (same base and sensor noise as the controlled run),
    shared by every controller of the case; read-only."""
    def compute():
        base = table_base(case)
        off = simulate(case.plant, base, zero_command(case, base.shape[0]), seed=case.seed)
        off.setflags(write=False)
        return off

    return UNCONTROLLED.get(case.key, compute)


def bound(case: BenchmarkCase) -> dict | None:
    """``bound_db`` and ``bound_out_of_sample_db`` of the case: the causal Wiener optimum
    (:mod:`.bound`) at every sensor with a known S; None on a multichannel plant (no bound)."""
    if case.multichannel:
        return None
    return BOUNDS.get(case.key, lambda: bound_db(
        case.scenario, case.plant, excitation(case), uncontrolled(case), table_base(case),
        identified_paths(case)[2], case.switch_on))
