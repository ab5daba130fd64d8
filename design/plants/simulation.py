"""Open-loop simulation of a plant: the function above the kernels' compiled loops.

:func:`simulate` runs a :class:`design.plants.base.Plant` from rest over a base motion and a
command (:mod:`design.plants.plant_dispatch` holds the loops); :func:`write_simulated_recording`
writes such a run as a rig recording CSV (the sysid format). The plant record itself
(:mod:`design.plants.base`) knows nothing of the loops, so the imports run one way:
``simulation -> plant_dispatch -> kernels -> base``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from design.plants.base import Plant
from design.plants.plant_dispatch import open_loop, open_loop_multichannel
from seatbase.errors import InputError
from sysid.timeseries import write_recording


def simulate(plant: Plant, base_accel_m_s2, command, seed: int = 0) -> np.ndarray:
    """Open-loop run of ``plant`` from rest (its noise seeded by ``seed``) -> (n, sensors).

    Single-channel plant: (n,) base acceleration (m/s^2) and (n,) command (command unit).
    Multichannel plant: (n, len(base_names)) base and (n, len(command_names)) commands (a 1-D
    array is taken as one channel only when the plant has one channel of that kind). Row k
    holds the sensors sampled at k (row 0: the plant at rest, before any input).
    """
    base = np.ascontiguousarray(base_accel_m_s2, dtype=float)
    cmd = np.ascontiguousarray(command, dtype=float)
    if not (np.all(np.isfinite(base)) and np.all(np.isfinite(cmd))):
        raise InputError("simulate: base and command must be finite")
    if plant.multichannel:
        base = _channels(base, plant.base_names, "base")
        cmd = _channels(cmd, plant.command_names, "command")
        if base.shape[0] != cmd.shape[0]:
            raise InputError(f"simulate: base has {base.shape[0]} samples, command "
                             f"{cmd.shape[0]}")
        return open_loop_multichannel(plant, plant.new_state(int(seed)), base, cmd)
    if base.ndim != 1 or cmd.shape != base.shape:
        raise InputError("simulate: base and command must be 1-D arrays of equal length")
    return open_loop(plant, plant.new_state(int(seed)), base, cmd)


def write_simulated_recording(plant: Plant, path, base_accel_m_s2, command,
                              seed: int = 0) -> Path:
    """Simulate ``plant`` (:func:`simulate`) and write a rig recording CSV (sysid format): base,
    command, sensors.

    A multichannel plant writes one column per base and command channel (its names); the
    units of its channels come from ``description["units"]`` where given.
    """
    outputs = simulate(plant, base_accel_m_s2, command, seed)
    base = np.asarray(base_accel_m_s2, dtype=float).reshape(outputs.shape[0], -1)
    cmd = np.asarray(command, dtype=float).reshape(outputs.shape[0], -1)
    channels = {name: base[:, j] for j, name in enumerate(plant.base_names)}
    channels.update({name: cmd[:, j] for j, name in enumerate(plant.command_names)})
    units = {name: "m/s^2" for name in plant.base_names}
    if plant.command_unit:
        units.update({name: plant.command_unit for name in plant.command_names})
    for k, name in enumerate(plant.sensor_names):
        channels[name] = outputs[:, k]
        units[name] = "1" if plant.command_unit == "1" else "m/s^2"
    units.update(plant.description.get("units", {}))
    return write_recording(path, plant.fs_hz, channels, units)


def _channels(values: np.ndarray, names: tuple[str, ...], what: str) -> np.ndarray:
    """``values`` as a C-contiguous (n, len(names)) array; a 1-D array only for one name."""
    if values.ndim == 1 and len(names) == 1:
        values = values[:, None]
    if values.ndim != 2 or values.shape[1] != len(names):
        raise InputError(f"simulate: {what} must be an (n, {len(names)}) array "
                         f"({', '.join(names)}), got shape {values.shape}")
    return np.ascontiguousarray(values)
