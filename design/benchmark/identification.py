"""Off-line identification of a scenario's paths, as a user would do it on the rig.

White noise on the command (base at rest) gives the secondary path S, white base acceleration
(no command) the primary path P, both as FIR models (``sysid.fir.identify_fir``) at the
scenario's error sensor, on the plant as it is at switch-on. The excitation levels are the
plant's own (``Plant.identification_command_rms``, ``Plant.identification_base_rms``).

A multichannel plant (:func:`identify_multichannel_paths`): uncorrelated white noises on all its
commands at once give the MIMO S, uncorrelated white base motion in all its base channels at
once the MIMO P (``sysid.mimo.identify_mimo_fir``), at its error sensors.
"""

from __future__ import annotations

import numpy as np

from design.plants import Plant
from design.plants.shaker_table import actual_base, actual_base_multichannel
from design.plants.simulation import simulate
from seatbase.errors import InputError
from sysid.fir import fit_percent, identify_fir
from sysid.mimo import identify_mimo_fir
from sysid.paths import PathModel

IDENT_DURATION_S = 20.0


def identify_paths(plant: Plant, error_sensor: str, taps: int, seed: int):
    """Return (S, P, S taps to every sensor): ``sysid.paths.PathModel`` FIR models of ``taps``
    taps to the error sensor, and a {sensor: FIR taps of S} map (for the optimum of each).

    The base is the table's actual motion (:func:`design.plants.shaker_table.actual_base`: its floor
    while at rest, the measured table motion for P). The command noise comes from
    ``default_rng(seed + 7919)``; the two recordings use the plant's sensor-noise seeds
    ``seed + 1`` and ``seed + 2``.
    """
    rng = np.random.default_rng(int(seed) + 7919)
    n = int(IDENT_DURATION_S * plant.fs_hz)
    idx = plant.sensor_index(error_sensor)
    u = plant.identification_command_rms * rng.standard_normal(n)
    at_rest = actual_base(plant, np.zeros(n), int(seed) + 1)  # the table's floor, if any
    outputs = simulate(plant, at_rest, u, seed=int(seed) + 1)
    y = outputs[:, idx]
    s_taps = identify_fir(u, y, taps)
    by_sensor = {name: (s_taps if k == idx else identify_fir(u, outputs[:, k], taps))
                 for k, name in enumerate(plant.sensor_names)}
    b = actual_base(plant, plant.identification_base_rms * rng.standard_normal(n),
                    int(seed) + 2)  # what the reference accelerometer on the table measures
    yp = simulate(plant, b, np.zeros(n), seed=int(seed) + 2)[:, idx]
    p_taps = identify_fir(b, yp, taps)

    def fir_out(x, h):
        return np.convolve(x, h)[: x.size]

    secondary = PathModel(kind="fir", fs_hz=plant.fs_hz, input="command", output=error_sensor,
                          taps=s_taps, fit_percent=fit_percent(y, fir_out(u, s_taps)),
                          method=f"benchmark white-noise FIR ({plant.command_unit})")
    primary = PathModel(kind="fir", fs_hz=plant.fs_hz, input="base_accel", output=error_sensor,
                        taps=p_taps, fit_percent=fit_percent(yp, fir_out(b, p_taps)),
                        method="benchmark white-noise FIR")
    return secondary, primary, by_sensor


def identify_multichannel_paths(plant: Plant, error_sensors, taps: int, seed: int):
    """Return (S, P) FIR taps of a multichannel plant at ``error_sensors``: S (n_err, n_cmd,
    taps), P (n_err, n_base, taps) (taps[i, j, k] multiplies channel j k samples before error
    i; :mod:`sysid.mimo`).

    S: independent white commands of ``Plant.identification_command_rms`` on every command
    channel at once, the table at rest (its floor, if any). P: independent white base demands in
    every base channel at once, at ``description["identification_base_rms"][name]`` (else
    ``Plant.identification_base_rms``), through the table's motion
    (:func:`design.plants.shaker_table.actual_base_multichannel`: the regressor is what the
    reference accelerometers measure), no command. 20 s each; noises from
    ``default_rng(seed + 7919)``, the recordings on the plant's noise seeds ``seed + 1`` and
    ``seed + 2``.
    """
    rng = np.random.default_rng(int(seed) + 7919)
    n = int(IDENT_DURATION_S * plant.fs_hz)
    idx = [plant.sensor_index(s) for s in error_sensors]
    if not idx:
        raise InputError("identify_multichannel_paths: no error sensor given")
    n_cmd, n_base = len(plant.command_names), len(plant.base_names)
    u = plant.identification_command_rms * rng.standard_normal((n, n_cmd))
    at_rest = actual_base_multichannel(plant, np.zeros((n, n_base)), int(seed) + 1)
    y = simulate(plant, at_rest, u, seed=int(seed) + 1)[:, idx]
    s_taps, _ = identify_mimo_fir([(u, y)], taps)
    levels = plant.description.get("identification_base_rms", {})
    scale = np.array([float(levels.get(name, plant.identification_base_rms))
                      for name in plant.base_names])
    b = actual_base_multichannel(plant, scale * rng.standard_normal((n, n_base)),
                                 int(seed) + 2)
    yp = simulate(plant, b, np.zeros((n, n_cmd)), seed=int(seed) + 2)[:, idx]
    p_taps, _ = identify_mimo_fir([(b, yp)], taps)
    return s_taps, p_taps
