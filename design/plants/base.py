"""What every plant shares: the :class:`Plant` record, the :class:`Occupant`, the registry.

A plant is a numba kernel ``kernel(pstate, pparams, base_accel_m_s2, command, outputs_out)``
that advances ONE sample: the base acceleration and the command of sample n are held over
[n, n+1) and ``outputs_out`` receives the sensor values sampled at n+1. All state lives in the
flat float64 ``pstate`` (mutated in place), all constants in ``pparams``. A plant kind is
registered once (:func:`register_plant`) with its name, its builder and its kernel's dispatch
code; everything else (the command line, the benchmark, the scenarios) learns of it from
:data:`PLANT_KINDS`. Built-in kernels are dispatched by code inside the compiled loops of
:mod:`design.plants.plant_dispatch` (cached on disk); a kind registered with ``code=0`` (a kernel
defined elsewhere, e.g. in a user's script) runs through the generic loop that takes the kernel
as an argument, which numba cannot cache: it is compiled once per process.

A multichannel (MC) plant (more than one command or base channel: :attr:`Plant.command_names`,
:attr:`Plant.base_names`) has the kernel ``kernel(pstate, pparams, base (n_base,),
commands (n_cmd,), outputs_out)`` with the same one-sample contract; it registers with
``code=0`` and runs through :func:`design.plants.plant_dispatch.open_loop_multichannel`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from design.power import DrivePower
from fitting.models import MechanicalSystem
from seatbase.errors import InputError

COUNTER_NAMES = ("saturated_samples", "end_stop_samples")


@dataclass(frozen=True)
class Occupant:
    """A named linear occupant: the fitted biodynamic model's or the dummy's
    :class:`fitting.models.MechanicalSystem` (matrices, seat couplings, body names)."""

    name: str
    system: MechanicalSystem

    @property
    def total_mass_kg(self) -> float:
        """Sum of the masses (the mass carried by the seat)."""
        return float(np.sum(self.system.mass_kg))


def noise_seed_words(seed: int) -> tuple[float, float]:
    """The noise generator's (high, low) 32-bit words for ``seed`` (splitmix64, never zero)."""
    z = (int(seed) + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
    z ^= z >> 31
    z = z or 1
    return float(z >> 32), float(z & 0xFFFFFFFF)


@dataclass(frozen=True)
class Plant:
    """A simulated plant: its kernel, constants, initial state, sensors and operating data.

    Attributes
    ----------
    name, code : registered kind and its kernel's dispatch code (0: a foreign kernel).
    fs_hz : sampling rate (Hz).
    sensor_names : the outputs, in the kernel's order.
    command_unit : unit of the command (e.g. "N" for a force demand; "" when not known, e.g.
        an identified path whose recording gave none).
    command_limit : the largest command the actuator takes, in ``command_unit``.
    kernel : the one-sample numba kernel.
    params, initial_state : flat float64 constants and state at rest.
    identification_command_rms : white command level for identifying S (``command_unit``).
    identification_base_rms : white base acceleration for identifying P (m/s^2).
    sensor_noise_rms : sensor noise r.m.s. (m/s^2), also the reference accelerometer's.
    noise_state_index : where the noise generator's two words live in the state (-1: none).
    counter_index : state index of each counter of :data:`COUNTER_NAMES` the kernel keeps.
    design_paths : (S, P) models the controllers are designed on, when the plant comes with
        them (an identified plant); None: the benchmark identifies them on the plant.
    online_noise_variance : the auxiliary noise variance an on-line identification uses on
        this plant (command unit^2; None: the controller's own default).
    online_time_constant_s : the cancellation's time constant (s) an on-line FXLMS uses with
        that noise on this plant (the rig's on-line rule; None: the controller's own default).
    table : parameters of the shaker table's motion (:mod:`design.plants.shaker_table`); None: the
        table does what it is asked.
    true_secondary_taps : the FIR (command -> error sensor) the plant really realises, when
        known (taps[k] multiplies the command k samples before the output).
    actuator_states : per actuator, (state index of the force it is part of (N), state index
        of its stroke velocity (m/s), its share of that force): what the closed loop stores
        for the drive power model; () when the plant has no actuators in its state.
    drive_power : the actuators' drive power model (:mod:`design.power`); None: none.
    description : JSON-able facts for records and reports.
    command_names : the commands, in the kernel's order (one: a single-channel plant).
    base_names : the base inputs, in the kernel's order (one: a single-channel plant). A plant
        with more than one of either is multichannel: its kernel takes arrays,
        ``kernel(pstate, pparams, base (n_base,), commands (n_cmd,), outputs_out)``.
    """

    name: str
    code: int
    fs_hz: float
    sensor_names: tuple[str, ...]
    command_unit: str
    command_limit: float
    kernel: Any
    params: np.ndarray
    initial_state: np.ndarray
    identification_command_rms: float
    identification_base_rms: float = 1.0
    sensor_noise_rms: float = 0.0
    noise_state_index: int = -1
    counter_index: dict[str, int] = field(default_factory=dict)
    design_paths: tuple | None = None
    online_noise_variance: float | None = None
    online_time_constant_s: float | None = None
    table: dict | None = None
    true_secondary_taps: np.ndarray | None = None
    actuator_states: tuple[tuple[int, int, float], ...] = ()
    drive_power: DrivePower | None = None
    description: dict = field(default_factory=dict)
    command_names: tuple[str, ...] = ("command",)
    base_names: tuple[str, ...] = ("base_accel",)

    @property
    def multichannel(self) -> bool:
        """True when the plant has more than one command or base input (array kernel)."""
        return len(self.command_names) > 1 or len(self.base_names) > 1

    def new_state(self, seed: int = 0) -> np.ndarray:
        """Return a fresh initial state (the plant at rest), its noise generator seeded."""
        state = self.initial_state.copy()
        if self.noise_state_index >= 0:
            i = self.noise_state_index
            state[i:i + 2] = noise_seed_words(seed)
        return state

    def sensor_index(self, sensor: str) -> int:
        """Index of a sensor name; unknown names are an InputError."""
        if sensor not in self.sensor_names:
            known = ", ".join(self.sensor_names)
            raise InputError(f"plant {self.name}: unknown sensor {sensor!r} (has: {known})")
        return self.sensor_names.index(sensor)

    def counters(self, pstate: np.ndarray) -> dict[str, float]:
        """The counters of :data:`COUNTER_NAMES` read from a state (0 where not kept)."""
        return {name: float(pstate[self.counter_index[name]]) if name in self.counter_index
                else 0.0 for name in COUNTER_NAMES}


@dataclass(frozen=True)
class PlantKind:
    """A registered plant: its name, builder (options -> :class:`Plant`) and a description."""

    name: str
    build: Callable[..., Plant]
    description: str


PLANT_KINDS: dict[str, PlantKind] = {}


def register_plant(kind: PlantKind) -> PlantKind:
    """Add a plant kind to :data:`PLANT_KINDS` (a second kind of the same name is an error)."""
    if kind.name in PLANT_KINDS and PLANT_KINDS[kind.name] != kind:
        raise ValueError(f"plant {kind.name!r} is registered already")
    PLANT_KINDS[kind.name] = kind
    return kind


def build_plant(name: str, **options) -> Plant:
    """Build a registered plant by name with its options (unknown names: InputError)."""
    if name not in PLANT_KINDS:
        raise InputError(f"unknown plant {name!r} (known: {', '.join(PLANT_KINDS)})")
    return PLANT_KINDS[name].build(**options)
